# embert-sim: the simulator worker daemon and its offline subcommands.
# Each subcommand lives in its own *_command.cc and registers itself from main.cc.
file(GLOB EMBERT_SIM_WORKER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(embert-sim ${EMBERT_SIM_WORKER_SOURCES})
target_link_libraries(embert-sim PRIVATE embert_sim embert_proto embert_version CLI11::CLI11 spdlog::spdlog
                                          nlohmann_json::nlohmann_json)
embert_target_defaults(embert-sim)
