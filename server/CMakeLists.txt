# embertd: the EmBERT inference daemon (DESIGN §1, §6).
add_executable(embertd main.cc)
target_link_libraries(embertd PRIVATE embert_model embert_proto embert_version CLI11::CLI11 spdlog::spdlog)
embert_target_defaults(embertd)
