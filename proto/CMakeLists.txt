# embert_proto: C++ messages and gRPC stubs generated from proto/embert/v1/*.proto, and the
# standard health service's (proto/grpc/health/v1/health.proto) for the client.
file(GLOB EMBERT_PROTO_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embert/v1/*.proto
     ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/*.proto ${CMAKE_CURRENT_SOURCE_DIR}/embert/state/v1/*.proto)

set(EMBERT_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${EMBERT_PROTO_OUT})

set(generated)
foreach(proto ${EMBERT_PROTO_FILES})
  get_filename_component(stem ${proto} NAME_WE)
  get_filename_component(dir ${proto} DIRECTORY)
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${dir})
  set(base ${EMBERT_PROTO_OUT}/${rel}/${stem})
  set(outs ${base}.pb.cc ${base}.pb.h ${base}.grpc.pb.cc ${base}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${EMBERT_PROTOC}
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${EMBERT_PROTO_OUT}
      --grpc_out=${EMBERT_PROTO_OUT}
      --plugin=protoc-gen-grpc=${EMBERT_GRPC_CPP_PLUGIN}
      ${proto}
    DEPENDS ${proto}
    COMMENT "protoc ${stem}.proto"
    VERBATIM)
  list(APPEND generated ${outs})
endforeach()

add_library(embert_proto STATIC ${generated})
target_include_directories(embert_proto PUBLIC ${EMBERT_PROTO_OUT})
target_link_libraries(embert_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# generated code is not ours to make warning-clean
target_compile_options(embert_proto PRIVATE -w)

# embert_rpc: hand-written pieces both daemons share at the gRPC edge.
add_library(embert_rpc STATIC rpc/src/auth.cc rpc/src/metrics.cc rpc/src/metrics_endpoint.cc rpc/src/parsed_call.cc
                              rpc/src/log_format.cc rpc/src/quoted_value.cc rpc/src/record_log.cc rpc/src/server_support.cc
                              rpc/src/socket_buffers.cc rpc/src/task_name.cc)
target_include_directories(embert_rpc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/rpc/include)
target_link_libraries(embert_rpc PUBLIC gRPC::grpc++ protobuf::libprotobuf absl::status absl::statusor absl::synchronization absl::time
                                 nlohmann_json::nlohmann_json
  PRIVATE gRPC::grpc++_reflection absl::strings spdlog::spdlog OpenSSL::Crypto ZLIB::ZLIB PkgConfig::CPPHTTPLIB)
embert_target_defaults(embert_rpc)

# embert_panorama: the wire panorama's box convention and its one conversion to the model's input
# (embertd, the client and embert-sim's DAgger rollouts all use it).
add_library(embert_panorama STATIC panorama/src/panorama.cc)
target_include_directories(embert_panorama PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/panorama/include)
target_link_libraries(embert_panorama PUBLIC embert_proto embert_model)
embert_target_defaults(embert_panorama)
