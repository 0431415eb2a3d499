// embert-sim: hosts simulator episodes and runs the simulator's offline jobs.
#include <cstdio>
#include <optional>

#include "CLI/CLI.hpp"
#include "commands.h"
#include "embert/rpc/command_line.h"
#include "embert/rpc/log_format.h"
#include "embert/version.h"

static int Main(int argc, char** argv) {
  CLI::App app{"embert-sim: headless household simulator with ALFRED task semantics"};
  app.set_version_flag("--version", std::string("embert-sim ") + EMBERT_VERSION_STRING);
  app.require_subcommand(0, 1);
  // what the libraries log, in the operators' format; `serve` sets its own level and format
  embert::rpc::SetUpLogging("embert-sim", embert::rpc::LogFormat::kLogfmt, "info");
  int exit_code = 0;
  // register subcommands here: embert::sim_worker::AddXCommand(app, &exit_code);
  embert::sim_worker::AddReplayCommand(app, &exit_code);
  embert::sim_worker::AddRenderCommand(app, &exit_code);
  embert::sim_worker::AddServeCommand(app, &exit_code);
  embert::sim_worker::AddGenerateCommand(app, &exit_code);
  embert::sim_worker::AddDatagenCommand(app, &exit_code);
  if (std::optional<int> done = embert::rpc::ParseCommandLine(app, argc, argv)) return *done;
  if (app.get_subcommands().empty()) std::fputs(app.help().c_str(), stdout);
  return exit_code;
}

int main(int argc, char** argv) { return embert::rpc::RunMain("embert-sim", Main, argc, argv); }
