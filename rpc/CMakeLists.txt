# embert_rpc: the hand-written pieces both daemons share at the gRPC edge (ids, listeners, TLS and
# tokens, the call gate and shutdown, the server runner, the idle registry, config tables, metrics).
add_library(embert_rpc STATIC src/auth.cc src/daemon_config.cc src/daemon_server.cc src/idle_registry.cc
                              src/log_format.cc src/metrics.cc src/metrics_endpoint.cc src/parsed_call.cc src/quoted_value.cc
                              src/record_log.cc src/server_support.cc src/socket_buffers.cc src/task_name.cc)
target_include_directories(embert_rpc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_rpc PUBLIC gRPC::grpc++ protobuf::libprotobuf absl::status absl::statusor absl::synchronization absl::time
                                 absl::flat_hash_map nlohmann_json::nlohmann_json
  PRIVATE gRPC::grpc++_reflection absl::strings spdlog::spdlog OpenSSL::Crypto ZLIB::ZLIB PkgConfig::CPPHTTPLIB)
embert_target_defaults(embert_rpc)
