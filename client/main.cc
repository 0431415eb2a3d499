// embert: opens sessions, drives episodes, evaluates splits, benchmarks.
#include <cstdio>
#include <optional>
#include <string>

#include "CLI/CLI.hpp"
#include "embert/client/channel.h"
#include "embert/client/command.h"
#include "embert/rpc/command_line.h"
#include "embert/rpc/log_format.h"
#include "embert/version.h"

namespace {

int Main(int argc, char** argv) {
  CLI::App app{"embert: command-line client for embertd and embert-sim"};
  app.set_version_flag("--version", std::string("embert ") + EMBERT_VERSION_STRING);
  app.require_subcommand(0, 1);
  // connection security for every subcommand, before or after its name
  app.fallthrough();
  embert::client::ChannelSecurity security;
  app.add_option("--token", security.token, "Bearer token sent to both daemons")->envname("EMBERT_TOKEN");
  app.add_option("--tls-ca", security.tls_ca, "PEM CA that signed the daemons' certificates: TLS on TCP")
      ->envname("EMBERT_TLS_CA");
  app.add_option("--tls-cert", security.tls_cert, "PEM client certificate (mutual TLS)")
      ->envname("EMBERT_TLS_CERT");
  app.add_option("--tls-key", security.tls_key, "PEM key of --tls-cert")->envname("EMBERT_TLS_KEY");
  embert::client::CommandRun run;
  embert::client::AddBenchCommand(app, &run);
  embert::client::AddRunCommand(app, &run);
  embert::client::AddEvalCommand(app, &run);
  embert::client::AddSessionCommand(app, &run);
  embert::client::AddDaggerCommand(app, &run);
  embert::client::AddAdminCommands(app, &run);
  std::string log_format = "logfmt";
  app.add_option("--log-format", log_format, "format of what the libraries log on stderr: logfmt or json")
      ->check(CLI::IsMember({"logfmt", "json"}));
  // --help and --version exit 0; every usage error exits 2 (docs/operations.md, exit codes)
  if (std::optional<int> done = embert::rpc::ParseCommandLine(app, argc, argv)) return *done;
  embert::rpc::SetUpLogging("embert", *embert::rpc::ParseLogFormat("--log-format", log_format), "warn");
  embert::client::SetDefaultChannelSecurity(security);
  if (run) return run();
  std::fputs(app.help().c_str(), stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return embert::rpc::RunMain("embert", Main, argc, argv); }
