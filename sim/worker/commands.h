// Subcommands of embert-sim. Each Add*Command registers one CLI11 subcommand
// whose callback runs it and sets *exit_code.
#ifndef EMBERT_SIM_WORKER_COMMANDS_H_
#define EMBERT_SIM_WORKER_COMMANDS_H_

#include "CLI/CLI.hpp"

namespace embert::sim_worker {

// (each command file adds its declaration here)
void AddReplayCommand(CLI::App& app, int* exit_code);    // replay_command.cc
void AddRenderCommand(CLI::App& app, int* exit_code);    // render_command.cc
void AddServeCommand(CLI::App& app, int* exit_code);     // serve_command.cc
void AddGenerateCommand(CLI::App& app, int* exit_code);  // generate_command.cc
void AddDatagenCommand(CLI::App& app, int* exit_code);   // datagen_command.cc

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_COMMANDS_H_
