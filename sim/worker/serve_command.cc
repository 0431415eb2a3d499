// `embert-sim serve`: hosts episodes over gRPC (embert.v1.Simulator) on TCP
// and Unix sockets until SIGTERM or SIGINT.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "commands.h"

#if EMBERT_WITH_RENDERING
#include "embert/rpc/daemon_server.h"
#include "service/serve_config.h"
#include "service/sim_server.h"
#include "spdlog/spdlog.h"

namespace embert::sim_worker {
namespace {

int RunServe(const ServeConfig& f, const std::string& ready_file) {
  // SIGTERM, SIGINT and SIGHUP are taken by sigwait() only; blocked before any thread starts
  const sigset_t signals = rpc::BlockDaemonSignals();
  f.SetUpLogging("embert-sim");  // operator logs on stderr, logfmt or JSON lines

  absl::StatusOr<SimServerConfig> config = f.ToServerConfig();  // validated by ResolveServeConfig
  if (!config.ok()) {
    std::fprintf(stderr, "embert-sim serve: %s\n", std::string(config.status().message()).c_str());
    return rpc::kExitUsage;
  }
  auto server = SimServer::Start(*config);
  if (!server.ok()) {
    spdlog::error("event=start_failed error=\"{}\"", std::string(server.status().message()));
    return rpc::kExitFailed;
  }
  for (const std::string& a : (*server)->addresses()) spdlog::info("event=listening address={}", a);
  if (!f.metrics_listen.empty()) {
    spdlog::info("event=metrics_listening address={}", (*server)->metrics_address());
  }
  spdlog::info("event=serving render_threads={} renderer=\"{}\" max_episodes={} alfred={}", f.render_threads,
               (*server)->renderer_description(), f.max_episodes, f.alfred);
  if (!ready_file.empty()) {
    if (absl::Status s = rpc::WriteReadyFile(ready_file, (*server)->addresses()); !s.ok()) {
      spdlog::error("event=ready_file_failed error=\"{}\"", std::string(s.message()));
    }
  }
  return rpc::ServeUntilSignalled(signals, (*server)->daemon(), f.shutdown_grace_s);
}

}  // namespace

void AddServeCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<ServeFlags>();
  CLI::App* cmd = app.add_subcommand("serve", "Host simulator episodes over gRPC (embert.v1.Simulator)");
  AddServeFlags(*cmd, flags.get());
  cmd->callback([flags, exit_code] {
    absl::StatusOr<ServeConfig> config = ResolveServeConfig(*flags);
    if (!config.ok()) {
      std::fprintf(stderr, "embert-sim serve: %s\n", std::string(config.status().message()).c_str());
      *exit_code = rpc::kExitUsage;
      return;
    }
    *exit_code = RunServe(*config, flags->ready_file);
  });
}

}  // namespace embert::sim_worker

#else  // observations are rendered: without the renderer there is nothing to serve

void embert::sim_worker::AddServeCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand("serve", "Host simulator episodes over gRPC (needs rendering)");
  cmd->allow_extras();
  cmd->callback([exit_code] {
    std::fputs("embert-sim serve: this build has EMBERT_WITH_RENDERING=OFF; rebuild with it ON\n", stderr);
    *exit_code = 2;
  });
}

#endif
