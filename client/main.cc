// embert: opens sessions, drives episodes, evaluates splits, benchmarks.
#include <cstdio>

#include "CLI/CLI.hpp"
#include "embert/client/command.h"
#include "embert/version.h"

int main(int argc, char** argv) {
  CLI::App app{"embert: command-line client for embertd and embert-sim"};
  app.set_version_flag("--version", std::string("embert ") + EMBERT_VERSION_STRING);
  app.require_subcommand(0, 1);
  embert::client::CommandRun run;
  embert::client::AddBenchCommand(app, &run);
  embert::client::AddRunCommand(app, &run);
  embert::client::AddEvalCommand(app, &run);
  embert::client::AddSessionCommand(app, &run);
  embert::client::AddAdminCommands(app, &run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error exits 2 (docs/operations.md, exit codes)
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (run) return run();
  std::fputs(app.help().c_str(), stdout);
  return 0;
}
