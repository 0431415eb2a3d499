#include "embert/rpc/daemon_server.h"

#include <pthread.h>

#include <cstdio>
#include <fstream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/rpc/parsed_call.h"
#include "spdlog/spdlog.h"

namespace embert::rpc {

absl::Status ServeSettings::Validate() const {
  if (absl::Status s = security.Validate(); !s.ok()) return s;
  if (!metrics_listen.empty()) {
    if (absl::StatusOr<HostPort> a = ParseHostPort("metrics_listen", metrics_listen); !a.ok())
      return a.status();
  }
  return absl::OkStatus();
}

DaemonServer::DaemonServer(ShutdownSteps steps) : steps_(std::move(steps)) {}

DaemonServer::~DaemonServer() { Shutdown(absl::ZeroDuration()); }

absl::Status DaemonServer::LoadTokens(const std::string& auth_tokens_file) {
  if (auth_tokens_file.empty()) return absl::OkStatus();
  absl::StatusOr<std::unique_ptr<Authenticator>> auth = Authenticator::Load(auth_tokens_file);
  if (!auth.ok()) return auth.status();
  auth_ = *std::move(auth);
  return absl::OkStatus();
}

absl::Status DaemonServer::Serve(const ServeSettings& settings, const ServedService& served) {
  calls_ = served.calls;
  calls_->RequireTokens(auth_.get());
  if (!settings.metrics_listen.empty()) {
    auto metrics = MetricsEndpoint::Start(settings.metrics_listen, *served.metrics);
    if (!metrics.ok()) return metrics.status();
    metrics_ = *std::move(metrics);
  }
  EnableHealthAndReflection();
  RouteProtobufLogs();
  grpc::ServerBuilder builder;
  if (served.configure) served.configure(builder);
  builder.RegisterService(served.service);
  ListenSecurity security = settings.security;
  security.tokens = auth_ != nullptr;
  absl::StatusOr<StartedServer> started = StartServer(builder, settings.listen, security);
  if (!started.ok()) return started.status();
  server_ = std::move(started->server);
  addresses_ = std::move(started->addresses);
  return absl::OkStatus();
}

void DaemonServer::Every(absl::Duration period, std::function<void()> tick) {
  periodic_.push_back(std::make_unique<PeriodicThread>(period, std::move(tick)));
}

int DaemonServer::Shutdown(absl::Duration grace) {
  if (shut_down_) return 0;
  shut_down_ = true;
  int unanswered = 0;
  // a server that never started listening has no calls
  if (server_ != nullptr) unanswered = ShutdownInTwoPhases(*server_, *calls_, grace);
  if (steps_.drained) steps_.drained();
  for (const std::unique_ptr<PeriodicThread>& p : periodic_) p->Stop();
  if (steps_.stopped) steps_.stopped();
  if (metrics_ != nullptr) metrics_->Stop();
  return unanswered;
}

absl::Status DaemonServer::ReloadTokens(int* tenants) {
  if (auth_ == nullptr) return absl::FailedPreconditionError("no auth_tokens_file is configured");
  return auth_->Reload(tenants);
}

sigset_t BlockDaemonSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  return set;
}

absl::Status WriteReadyFile(const std::string& path, const std::vector<std::string>& addresses) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    for (const std::string& a : addresses) out << a << "\n";
    if (!out.flush()) return absl::UnavailableError(absl::StrCat("ready file ", tmp, " cannot be written"));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    return absl::UnavailableError(absl::StrCat("ready file ", tmp, " cannot be renamed to ", path));
  }
  return absl::OkStatus();
}

int ServeUntilSignalled(const sigset_t& signals, DaemonServer& daemon, int grace_s) {
  int sig = 0;
  for (;;) {
    sigwait(&signals, &sig);
    if (sig != SIGHUP) break;
    // SIGHUP: the tokens file again, what the tenants hold kept
    int tenants = 0;
    if (absl::Status s = daemon.ReloadTokens(&tenants); s.ok()) {
      spdlog::info("event=tokens_reloaded tenants={}", tenants);
    } else {
      spdlog::error("event=tokens_reload_failed error=\"{}\"", std::string(s.message()));
    }
  }
  spdlog::info("event=shutdown_started signal={} grace_s={}", sig == SIGTERM ? "SIGTERM" : "SIGINT", grace_s);
  const int unanswered = daemon.Shutdown(absl::Seconds(grace_s));
  if (unanswered > 0) {
    // the grace ran out: their clients got CANCELLED, not an answer
    spdlog::error("event=shutdown_done unanswered={} grace_s={}", unanswered, grace_s);
    return kExitUnanswered;
  }
  spdlog::info("event=shutdown_done unanswered=0");
  return kExitOk;
}

}  // namespace embert::rpc
