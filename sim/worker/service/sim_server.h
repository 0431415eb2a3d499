// embert-sim's gRPC server: the Simulator service, grpc.health.v1.Health and
// server reflection on every listen address, the render pool and the
// idle-episode reaper.
#ifndef EMBERT_SIM_WORKER_SERVICE_SIM_SERVER_H_
#define EMBERT_SIM_WORKER_SERVICE_SIM_SERVER_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "embert/rpc/daemon_server.h"
#include "embert/sim/render/renderer.h"
#include "service/render_pool.h"
#include "service/simulator_service.h"

namespace embert::sim_worker {

// the largest values SimServerConfig::Validate() takes (embert-sim serve's config keys share them)
inline constexpr int kMaxRenderThreads = 64;
inline constexpr int kMaxEpisodesLimit = 100000;
inline constexpr int kMaxIdleTimeoutS = 86400;

// listen, security, auth_tokens_file and metrics_listen: rpc::ServeSettings.
struct SimServerConfig : rpc::ServeSettings {
  int render_threads = 1;
  sim::render::RendererOptions renderer;
  SimServiceConfig service;
  int max_message_bytes = 64 << 20;
  // durable episodes (service.state_dir): "step" fdatasyncs each record before the answer,
  // "interval" leaves the syncing to the kernel
  std::string durability = "step";

  // InvalidArgument naming the field.
  absl::Status Validate() const;
};

class SimServer {
 public:
  // Starts the render pool (one EGL context per thread), binds every address
  // and serves with health SERVING, and GET /metrics on metrics_listen when it
  // is set (rpc::DaemonServer). UNAVAILABLE naming the address if one cannot
  // be bound; the renderer's error if rendering cannot start.
  static absl::StatusOr<std::unique_ptr<SimServer>> Start(const SimServerConfig& config);
  ~SimServer();  // Shutdown(0) if not done

  // the addresses bound, in config order, TCP ports resolved
  const std::vector<std::string>& addresses() const { return daemon_.addresses(); }
  // the bound metrics address ("host:port", port resolved); "" when metrics are off
  std::string metrics_address() const { return daemon_.metrics_address(); }
  const std::string& renderer_description() const { return pool_->description(); }

  // Health NOT_SERVING, stop accepting, let in-flight calls finish until
  // `grace`, drain the render pool, stop the reaper (rpc::ShutdownInTwoPhases),
  // then the metrics endpoint.
  // Returns how many calls were still unanswered when `grace` ran out (0:
  // every call was answered; a second call returns 0). Idempotent.
  int Shutdown(absl::Duration grace) { return daemon_.Shutdown(grace); }

  SimulatorService& service() { return *service_; }
  rpc::DaemonServer& daemon() { return daemon_; }

  // Re-reads auth_tokens_file (SIGHUP): open episodes stay with their
  // tenants. The file's error, the old table kept, when it does not parse;
  // FAILED_PRECONDITION when the server takes no tokens.
  absl::Status ReloadTokens(int* tenants = nullptr) { return daemon_.ReloadTokens(tenants); }

 private:
  SimServer();
  absl::Status RestoreEpisodes();

  std::unique_ptr<RenderPool> pool_;
  std::unique_ptr<SimulatorService> service_;
  rpc::DaemonServer daemon_;  // serves service_: stopped and destroyed first
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_SIM_SERVER_H_
