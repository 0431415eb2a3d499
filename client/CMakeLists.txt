# embert: the command-line client (DESIGN §1).
add_executable(embert main.cc)
target_link_libraries(embert PRIVATE embert_proto embert_version CLI11::CLI11 spdlog::spdlog)
embert_target_defaults(embert)
