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
#include "embert/rpc/metrics_endpoint.h"
#include "embert/rpc/server_support.h"
#include "embert/sim/render/renderer.h"
#include "service/render_pool.h"
#include "service/simulator_service.h"

namespace embert::sim_worker {

// the largest values SimServerConfig::Validate() takes (embert-sim serve's config keys share them)
inline constexpr int kMaxRenderThreads = 64;
inline constexpr int kMaxEpisodesLimit = 100000;
inline constexpr int kMaxIdleTimeoutS = 86400;

struct SimServerConfig {
  std::vector<std::string> listen;  // "unix:/path", "host:port" (port 0 picks one)
  int render_threads = 1;
  sim::render::RendererOptions renderer;
  SimServiceConfig service;
  int max_message_bytes = 64 << 20;
  rpc::ListenSecurity security;  // TLS on TCP, Unix socket mode and group
  std::string auth_tokens_file;  // tenants and their tokens' digests (rpc/auth.h); "" = no tokens
  // durable episodes (service.state_dir): "step" fdatasyncs each record before the answer,
  // "interval" leaves the syncing to the kernel
  std::string durability = "step";
  std::string metrics_listen;  // "HOST:PORT" serving GET /metrics (port 0 picks one); "" = off

  // InvalidArgument naming the field.
  absl::Status Validate() const;
};

class SimServer {
 public:
  // Starts the render pool (one EGL context per thread), binds every address
  // and serves with health SERVING, and GET /metrics on metrics_listen when it
  // is set. UNAVAILABLE naming the address if one cannot be bound; the
  // renderer's error if rendering cannot start.
  static absl::StatusOr<std::unique_ptr<SimServer>> Start(const SimServerConfig& config);
  ~SimServer();  // Shutdown(0) if not done

  // the addresses bound, in config order, TCP ports resolved
  const std::vector<std::string>& addresses() const { return addresses_; }
  // the bound metrics address ("host:port", port resolved); "" when metrics are off
  std::string metrics_address() const { return metrics_ != nullptr ? metrics_->address() : ""; }
  const std::string& renderer_description() const { return pool_->description(); }

  // Health NOT_SERVING, stop accepting, let in-flight calls finish until
  // `grace`, drain the render pool, stop the reaper (rpc::ShutdownInTwoPhases),
  // then the metrics endpoint.
  // Returns how many calls were still unanswered when `grace` ran out (0:
  // every call was answered; a second call returns 0). Idempotent.
  int Shutdown(absl::Duration grace);

  SimulatorService& service() { return *service_; }

  // Re-reads auth_tokens_file (SIGHUP): open episodes stay with their
  // tenants. The file's error, the old table kept, when it does not parse;
  // FAILED_PRECONDITION when the server takes no tokens.
  absl::Status ReloadTokens(int* tenants = nullptr);

 private:
  SimServer() = default;

  std::unique_ptr<rpc::Authenticator> auth_;  // before service_: the gate points at it
  std::unique_ptr<RenderPool> pool_;
  std::unique_ptr<SimulatorService> service_;
  std::unique_ptr<rpc::MetricsEndpoint> metrics_;  // serves service_->metrics(): stops first
  std::unique_ptr<grpc::Server> server_;
  std::vector<std::string> addresses_;
  std::unique_ptr<rpc::PeriodicThread> reaper_;
  bool shut_down_ = false;
};

}  // namespace embert::sim_worker

#endif  // EMBERT_SIM_WORKER_SERVICE_SIM_SERVER_H_
