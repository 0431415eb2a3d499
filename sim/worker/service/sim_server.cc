#include "service/sim_server.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "embert/rpc/parsed_call.h"
#include "embert/rpc/server_support.h"

namespace embert::sim_worker {

absl::Status SimServerConfig::Validate() const {
  if (listen.empty()) return absl::InvalidArgumentError("listen: at least one address is needed");
  for (const std::string& a : listen) {
    const bool is_unix = a.rfind("unix:", 0) == 0;
    if ((is_unix && a.size() <= 5) || (!is_unix && a.rfind(':') == std::string::npos)) {
      return absl::InvalidArgumentError(
          absl::StrCat("listen = \"", a, "\" is neither host:port nor unix:/path"));
    }
  }
  if (render_threads < 1 || render_threads > kMaxRenderThreads) {
    return absl::InvalidArgumentError(
        absl::StrCat("render_threads = ", render_threads, " is outside [1, ", kMaxRenderThreads, "]"));
  }
  if (service.max_episodes < 1 || service.max_episodes > kMaxEpisodesLimit) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_episodes = ", service.max_episodes, " is outside [1, ", kMaxEpisodesLimit, "]"));
  }
  if (service.idle_timeout_s < 1 || service.idle_timeout_s > kMaxIdleTimeoutS) {
    return absl::InvalidArgumentError(
        absl::StrCat("idle_timeout_s = ", service.idle_timeout_s, " is outside [1, ", kMaxIdleTimeoutS, "]"));
  }
  if (service.tenant_max_episodes < 0 || service.tenant_max_episodes > kMaxEpisodesLimit) {
    return absl::InvalidArgumentError(absl::StrCat("tenant_max_episodes = ", service.tenant_max_episodes,
                                                   " is outside [0, ", kMaxEpisodesLimit, "]"));
  }
  if (durability != "step" && durability != "interval") {
    return absl::InvalidArgumentError(
        absl::StrCat("durability = \"", durability, "\" is neither step nor interval"));
  }
  if (absl::Status s = security.Validate(); !s.ok()) return s;
  if (!metrics_listen.empty()) {
    if (auto a = rpc::ParseHostPort("metrics_listen", metrics_listen); !a.ok()) return a.status();
  }
  return renderer.Validate();
}

absl::Status SimServer::ReloadTokens(int* tenants) {
  if (auth_ == nullptr) return absl::FailedPreconditionError("no auth_tokens_file is configured");
  return auth_->Reload(tenants);
}

absl::StatusOr<std::unique_ptr<SimServer>> SimServer::Start(const SimServerConfig& config) {
  if (absl::Status s = config.Validate(); !s.ok()) return s;
  std::unique_ptr<SimServer> server(new SimServer());
  if (!config.auth_tokens_file.empty()) {
    auto auth = rpc::Authenticator::Load(config.auth_tokens_file);
    if (!auth.ok()) return auth.status();
    server->auth_ = std::move(*auth);
  }
  auto pool = RenderPool::Start(config.render_threads, config.renderer);
  if (!pool.ok()) return pool.status();
  server->pool_ = std::move(*pool);
  server->service_ = std::make_unique<SimulatorService>(config.service, server->pool_.get());
  server->service_->calls().RequireTokens(server->auth_.get());
  if (absl::Status s = server->service_->OpenStateDir(config.durability == "step"); !s.ok()) return s;
  if (!config.service.state_dir.empty()) {
    // episodes are rebuilt by replay, which renders: on a render thread, before serving
    absl::Notification restored;
    SimulatorService* service = server->service_.get();
    if (!server->pool_->Submit([service, &restored](RenderSlot& slot) {
          service->RestoreEpisodes(slot);
          restored.Notify();
        })) {
      return absl::UnavailableError("the render pool stopped before the episodes were restored");
    }
    restored.WaitForNotification();
  }
  if (!config.metrics_listen.empty()) {
    auto metrics = rpc::MetricsEndpoint::Start(config.metrics_listen, server->service_->metrics());
    if (!metrics.ok()) return metrics.status();
    server->metrics_ = *std::move(metrics);
  }

  rpc::EnableHealthAndReflection();
  rpc::RouteProtobufLogs();
  grpc::ServerBuilder builder;
  builder.SetMaxReceiveMessageSize(config.max_message_bytes);
  builder.SetMaxSendMessageSize(config.max_message_bytes);
  builder.RegisterService(server->service_.get());
  rpc::ListenSecurity security = config.security;
  security.tokens = server->auth_ != nullptr;
  auto started = rpc::StartServer(builder, config.listen, security);
  if (!started.ok()) return started.status();
  server->server_ = std::move(started->server);
  server->addresses_ = std::move(started->addresses);

  // idle episodes are dropped within a quarter of a second of their deadline
  SimServer* raw = server.get();
  server->reaper_ = std::make_unique<rpc::PeriodicThread>(absl::Milliseconds(250),
                                                          [raw] { raw->service_->ExpireIdleEpisodes(); });
  return server;
}

SimServer::~SimServer() { Shutdown(absl::ZeroDuration()); }

int SimServer::Shutdown(absl::Duration grace) {
  if (shut_down_) return 0;
  shut_down_ = true;
  int unanswered = 0;
  if (server_ != nullptr) {
    // calls taken still run on the render pool while they drain
    unanswered = rpc::ShutdownInTwoPhases(*server_, service_->calls(), grace);
  }
  if (pool_ != nullptr) pool_->Stop();
  if (reaper_ != nullptr) reaper_->Stop();
  if (metrics_ != nullptr) metrics_->Stop();
  return unanswered;
}

}  // namespace embert::sim_worker
