// `embert-sim serve`: hosts episodes over gRPC (embert.v1.Simulator) on TCP
// and Unix sockets until SIGTERM or SIGINT.
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "commands.h"

#if EMBERT_WITH_RENDERING
#include "embert/sim/render/gl_context.h"
#include "service/sim_server.h"
#include "spdlog/sinks/stdout_sinks.h"
#include "spdlog/spdlog.h"

namespace embert::sim_worker {
namespace {

struct ServeFlags {
  std::vector<std::string> listen = {"127.0.0.1:50061"};  // the client's default sim address
  int render_threads = 1;
  int max_episodes = 64;
  int idle_timeout_s = 600;
  std::string alfred;
  std::string platform = "auto";
  std::string asset_dir;
  std::string ready_file;
  std::string log_level = "info";
  int shutdown_grace_s = 10;
  std::string tls_cert, tls_key, tls_client_ca, unix_socket_group, auth_tokens_file;
  std::string state_dir, durability = "step";
  int tenant_max_episodes = 0;
  std::string metrics_listen;  // "" = off
};

void SetUpLogging(const std::string& level) {
  auto logger = spdlog::stderr_logger_mt("embert-sim");
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%fZ level=%l %v", spdlog::pattern_time_type::utc);
  logger->set_level(spdlog::level::from_str(level));
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

int RunServe(const ServeFlags& f) {
  // SIGTERM, SIGINT and SIGHUP are taken by sigwait() only; blocked before any thread starts
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  SetUpLogging(f.log_level);

  SimServerConfig config;
  config.listen = f.listen;
  config.render_threads = f.render_threads;
  config.service.max_episodes = f.max_episodes;
  config.service.idle_timeout_s = f.idle_timeout_s;
  config.service.alfred_root = f.alfred;
  config.renderer.asset_dir = f.asset_dir;
  config.service.tenant_max_episodes = f.tenant_max_episodes;
  config.security = {f.tls_cert, f.tls_key, f.tls_client_ca, f.unix_socket_group};
  config.auth_tokens_file = f.auth_tokens_file;
  config.service.state_dir = f.state_dir;
  config.durability = f.durability;
  config.metrics_listen = f.metrics_listen;
  auto platform = sim::render::ParseEglPlatform(f.platform);
  if (!platform.ok()) {
    std::fprintf(stderr, "embert-sim serve: --platform: %s\n",
                 std::string(platform.status().message()).c_str());
    return 2;
  }
  config.renderer.platform = *platform;
  if (absl::Status s = config.Validate(); !s.ok()) {
    std::fprintf(stderr, "embert-sim serve: %s\n", std::string(s.message()).c_str());
    return 2;
  }
  auto server = SimServer::Start(config);
  if (!server.ok()) {
    spdlog::error("event=start_failed error=\"{}\"", std::string(server.status().message()));
    return 1;
  }
  for (const std::string& a : (*server)->addresses()) spdlog::info("event=listening address={}", a);
  if (!f.metrics_listen.empty()) {
    spdlog::info("event=metrics_listening address={}", (*server)->metrics_address());
  }
  spdlog::info("event=serving render_threads={} renderer=\"{}\" max_episodes={} alfred={}",
               f.render_threads, (*server)->renderer_description(), f.max_episodes, f.alfred);
  if (!f.ready_file.empty()) {
    // written whole, then renamed, so a watcher never reads half a file
    std::string tmp = f.ready_file + ".tmp";
    {
      std::ofstream out(tmp);
      for (const std::string& a : (*server)->addresses()) out << a << "\n";
    }
    std::rename(tmp.c_str(), f.ready_file.c_str());
  }
  int sig = 0;
  for (;;) {
    sigwait(&signals, &sig);
    if (sig != SIGHUP) break;
    int tenants = 0;
    if (absl::Status s = (*server)->ReloadTokens(&tenants); s.ok()) {
      spdlog::info("event=tokens_reloaded tenants={}", tenants);
    } else {
      spdlog::error("event=tokens_reload_failed error=\"{}\"", std::string(s.message()));
    }
  }
  spdlog::info("event=shutdown_started signal={} grace_s={}", sig == SIGTERM ? "SIGTERM" : "SIGINT",
               f.shutdown_grace_s);
  const int unanswered = (*server)->Shutdown(absl::Seconds(f.shutdown_grace_s));
  if (unanswered > 0) {
    // the grace ran out: their clients got CANCELLED, not an answer
    spdlog::error("event=shutdown_done unanswered={} grace_s={}", unanswered, f.shutdown_grace_s);
    return 3;
  }
  spdlog::info("event=shutdown_done unanswered=0");
  return 0;
}

}  // namespace

void AddServeCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<ServeFlags>();
  const char* env_alfred = std::getenv("EMBERT_ALFRED_DIR");
  flags->alfred = env_alfred != nullptr ? env_alfred : "data/alfred";
  CLI::App* cmd = app.add_subcommand("serve", "Host simulator episodes over gRPC (embert.v1.Simulator)");
  cmd->add_option("--listen", flags->listen, "Address to serve on: unix:/path or host:port (repeatable)")
      ->capture_default_str();
  cmd->add_option("--render-threads", flags->render_threads,
                  "Render threads, each with its own EGL context")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--max-episodes", flags->max_episodes, "Episodes open at once")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--idle-timeout-s", flags->idle_timeout_s,
                  "Seconds without a call before an episode is dropped (default and maximum)")
      ->check(CLI::Range(1, 86400))
      ->capture_default_str();
  cmd->add_option("--alfred", flags->alfred, "ALFRED root (json_2.1.0/, layouts/); env EMBERT_ALFRED_DIR")
      ->capture_default_str();
  cmd->add_option("--platform", flags->platform, "EGL platform: auto, surfaceless or device")
      ->capture_default_str();
  cmd->add_option("--asset-dir", flags->asset_dir, "Class meshes (default: the build's assets)");
  cmd->add_option("--ready-file", flags->ready_file,
                  "Written with the bound addresses once serving");
  cmd->add_option("--log-level", flags->log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  cmd->add_option("--shutdown-grace-s", flags->shutdown_grace_s,
                  "Seconds in-flight calls may take after SIGTERM")
      ->capture_default_str();
  cmd->add_option("--tls-cert", flags->tls_cert, "PEM certificate chain: TLS on every TCP address (with --tls-key)");
  cmd->add_option("--tls-key", flags->tls_key, "PEM private key of --tls-cert");
  cmd->add_option("--tls-client-ca", flags->tls_client_ca,
                  "PEM CA: clients must present a certificate it signed (mutual TLS)");
  cmd->add_option("--unix-socket-group", flags->unix_socket_group,
                  "Group of the Unix sockets (created with mode 0660)");
  cmd->add_option("--auth-tokens-file", flags->auth_tokens_file,
                  "Tenants, one `NAME SHA256HEX` a line: calls need `authorization: Bearer TOKEN`; re-read on "
                  "SIGHUP");
  cmd->add_option("--state-dir", flags->state_dir,
                  "Folder where episodes are kept across restarts and crashes (rebuilt by replay)");
  cmd->add_option("--durability", flags->durability,
                  "step (fdatasync each action before answering) or interval (the kernel syncs)")
      ->check(CLI::IsMember({"step", "interval"}))
      ->capture_default_str();
  cmd->add_option("--tenant-max-episodes", flags->tenant_max_episodes,
                  "Most episodes one tenant holds (0: --max-episodes)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  cmd->add_option("--metrics-listen", flags->metrics_listen,
                  "HOST:PORT serving Prometheus metrics at GET /metrics (port 0 picks one); empty: off");
  cmd->callback([flags, exit_code] { *exit_code = RunServe(*flags); });
}

}  // namespace embert::sim_worker

#else  // observations are rendered: without the renderer there is nothing to serve

void embert::sim_worker::AddServeCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand("serve", "Host simulator episodes over gRPC (needs rendering)");
  cmd->allow_extras();
  cmd->callback([exit_code] {
    std::fputs("embert-sim serve: this build has EMBERT_WITH_RENDERING=OFF; rebuild with it ON\n",
               stderr);
    *exit_code = 2;
  });
}

#endif
