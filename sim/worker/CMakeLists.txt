# embert-sim: the simulator worker daemon and its offline subcommands.
add_executable(embert-sim main.cc)
target_link_libraries(embert-sim PRIVATE embert_sim embert_proto embert_version CLI11::CLI11 spdlog::spdlog)
embert_target_defaults(embert-sim)
