# embert-sim: the simulator worker daemon and its offline subcommands.
# Each subcommand lives in its own *_command.cc and registers itself from main.cc.
file(GLOB EMBERT_SIM_WORKER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(embert-sim ${EMBERT_SIM_WORKER_SOURCES})
# embert_datagen writes datagen's shards (embert_safetensors: the half floats of the features)
target_link_libraries(embert-sim PRIVATE embert_sim embert_proto embert_rpc embert_version embert_datagen
                                          embert_safetensors CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
# the Simulator gRPC service (service/*.cc), a library so that tests link it; it renders
if(EMBERT_WITH_RENDERING)
  file(GLOB EMBERT_SIM_SERVICE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/service/*.cc)
  add_library(embert_sim_service STATIC ${EMBERT_SIM_SERVICE_SOURCES})
  target_include_directories(embert_sim_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(embert_sim_service
    PUBLIC embert_sim embert_proto embert_panorama embert_rpc gRPC::grpc++ gRPC::grpc++_reflection absl::synchronization
           CLI11::CLI11
    PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json ${OpenCV_LIBS})
  target_include_directories(embert_sim_service SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  embert_target_defaults(embert_sim_service)
  target_link_libraries(embert-sim PRIVATE embert_sim_service)
endif()
embert_target_defaults(embert-sim)
