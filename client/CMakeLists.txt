# embert: the command-line client (DESIGN §1).
# embert_client holds the subcommands and helpers (src/*.cc, one file per
# subcommand); main.cc only registers them. embert_datagen: `embert dagger` writes training shards.
file(GLOB EMBERT_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(embert_client STATIC ${EMBERT_CLIENT_SOURCES})
target_include_directories(embert_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(embert_client
  PUBLIC embert_panorama embert_proto embert_rpc embert_datagen gRPC::grpc++ CLI11::CLI11 absl::status absl::statusor
         absl::time absl::strings
  PRIVATE embert_version spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
# recordings (recording.cc) draw and encode frames with OpenCV
target_link_libraries(embert_client PRIVATE ${OpenCV_LIBS})
target_include_directories(embert_client SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# and move the MP4's index in front (mp4_faststart.cc) with libavformat
pkg_check_modules(LIBAVFORMAT REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil)
target_link_libraries(embert_client PRIVATE PkgConfig::LIBAVFORMAT)
embert_target_defaults(embert_client)

add_executable(embert main.cc)
target_link_libraries(embert PRIVATE embert_client embert_version CLI11::CLI11)
embert_target_defaults(embert)
