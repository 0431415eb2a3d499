# embertd: the EmBERT inference daemon (DESIGN §1, §6).
# embert_server holds everything but main() so that tests link it.
add_library(embert_server STATIC
  src/agent_service.cc
  src/config.cc
  src/convert.cc
  src/flags.cc
  src/server.cc
  src/session_registry.cc
  src/session_store.cc
  src/stats.cc
  src/step_batcher.cc
  src/step_executor.cc
  src/validate.cc
)
target_include_directories(embert_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_server
  PUBLIC embert_model embert_panorama embert_policy embert_proto embert_rpc gRPC::grpc++ CLI11::CLI11
         absl::status absl::statusor absl::synchronization absl::time absl::flat_hash_map
         absl::flat_hash_set absl::strings
  PRIVATE embert_version spdlog::spdlog nlohmann_json::nlohmann_json
          gRPC::grpc++_reflection)
embert_target_defaults(embert_server)

add_executable(embertd main.cc)
target_link_libraries(embertd PRIVATE embert_server embert_version spdlog::spdlog)
embert_target_defaults(embertd)
