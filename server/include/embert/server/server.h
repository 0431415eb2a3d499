// embertd's gRPC server: the Agent service, grpc.health.v1.Health and server
// reflection on every listen address, plus the idle-session reaper.
//
//   auto server = EmbertServer::Start(config, *model);
//   ...                       // serve
//   (*server)->Shutdown(absl::Seconds(30));
#ifndef EMBERT_SERVER_SERVER_H_
#define EMBERT_SERVER_SERVER_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "embert/model/model.h"
#include "embert/rpc/metrics_endpoint.h"
#include "embert/rpc/server_support.h"
#include "embert/server/agent_service.h"
#include "embert/server/config.h"

namespace embert::server {

class EmbertServer {
 public:
  // Binds every address of config.listen ("host:port", port 0 picks one;
  // "unix:/path") and starts serving with health SERVING, and GET /metrics on
  // config.metrics_listen when it is set. `model` must outlive the server.
  // UNAVAILABLE naming the address if one cannot be bound.
  static absl::StatusOr<std::unique_ptr<EmbertServer>> Start(const ServerConfig& config,
                                                             const model::Model& model);
  ~EmbertServer();  // Shutdown(0) if not done

  // The addresses actually bound, in config.listen order (TCP ports resolved).
  const std::vector<std::string>& addresses() const { return addresses_; }
  // The bound metrics address ("host:port", port resolved); "" when metrics are off.
  std::string metrics_address() const { return metrics_ != nullptr ? metrics_->address() : ""; }

  // Health NOT_SERVING, stop accepting calls, let in-flight calls finish
  // (those still running after `grace` are cancelled), run queued steps,
  // stop the reaper (rpc::ShutdownInTwoPhases), then the metrics endpoint. Returns how many calls were
  // still unanswered when `grace` ran out (0: every call was answered; a
  // second call returns 0). Idempotent.
  int Shutdown(absl::Duration grace);

  AgentService& service() { return *service_; }

  // Re-reads auth_tokens_file (SIGHUP): open sessions stay with their
  // tenants. The file's error, the old table kept, when it does not parse;
  // FAILED_PRECONDITION when the server takes no tokens.
  absl::Status ReloadTokens(int* tenants = nullptr);

 private:
  EmbertServer() = default;

  std::unique_ptr<rpc::Authenticator> auth_;  // before service_: its gate points at it
  std::unique_ptr<AgentService> service_;
  std::unique_ptr<rpc::MetricsEndpoint> metrics_;  // serves service_->metrics(): stops first
  std::unique_ptr<grpc::Server> server_;
  std::vector<std::string> addresses_;
  std::unique_ptr<rpc::PeriodicThread> reaper_;
  std::unique_ptr<rpc::PeriodicThread> syncer_;  // durability = interval
  bool shut_down_ = false;
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_SERVER_H_
