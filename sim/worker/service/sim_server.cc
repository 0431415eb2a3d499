#include "service/sim_server.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "embert/rpc/daemon_config.h"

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
  if (absl::Status s = rpc::CheckDurability(durability); !s.ok()) return s;
  if (absl::Status s = ServeSettings::Validate(); !s.ok()) return s;
  return renderer.Validate();
}

SimServer::SimServer()
    : daemon_({/*drained=*/[this] {
                 // calls taken still run on the render pool while they drain
                 if (pool_ != nullptr) pool_->Stop();
               },
               /*stopped=*/{}}) {}

SimServer::~SimServer() { Shutdown(absl::ZeroDuration()); }

// episodes are rebuilt by replay, which renders: on a render thread, before serving
absl::Status SimServer::RestoreEpisodes() {
  absl::Notification restored;
  SimulatorService* service = service_.get();
  if (!pool_->Submit([service, &restored](RenderSlot& slot) {
        service->RestoreEpisodes(slot);
        restored.Notify();
      })) {
    return absl::UnavailableError("the render pool stopped before the episodes were restored");
  }
  restored.WaitForNotification();
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<SimServer>> SimServer::Start(const SimServerConfig& config) {
  if (absl::Status s = config.Validate(); !s.ok()) return s;
  std::unique_ptr<SimServer> server(new SimServer());
  if (absl::Status s = server->daemon_.LoadTokens(config.auth_tokens_file); !s.ok()) return s;
  auto pool = RenderPool::Start(config.render_threads, config.renderer);
  if (!pool.ok()) return pool.status();
  server->pool_ = std::move(*pool);
  server->service_ = std::make_unique<SimulatorService>(config.service, server->pool_.get());
  if (absl::Status s = server->service_->OpenStateDir(config.durability == "step"); !s.ok()) return s;
  if (!config.service.state_dir.empty()) {
    if (absl::Status s = server->RestoreEpisodes(); !s.ok()) return s;
  }
  SimulatorService& service = *server->service_;
  auto configure = [&config](grpc::ServerBuilder& builder) {
    builder.SetMaxReceiveMessageSize(config.max_message_bytes);
    builder.SetMaxSendMessageSize(config.max_message_bytes);
  };
  if (absl::Status s =
          server->daemon_.Serve(config, {&service, &service.calls(), &service.metrics(), configure});
      !s.ok()) {
    return s;
  }
  // idle episodes are dropped within a quarter of a second of their deadline
  server->daemon_.Every(absl::Milliseconds(250), [raw = &service] { raw->ExpireIdleEpisodes(); });
  return server;
}

}  // namespace embert::sim_worker
