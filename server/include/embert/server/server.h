// embertd's gRPC server: the Agent service, grpc.health.v1.Health and server
// reflection on every listen address (rpc::DaemonServer), plus the
// idle-session reaper and the state_dir syncer.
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
#include "embert/rpc/daemon_server.h"
#include "embert/server/agent_service.h"
#include "embert/server/config.h"

namespace embert::server {

// Keeps glibc's mmap threshold fixed at its default, 128 KiB, unless the
// MALLOC_MMAP_THRESHOLD_ environment variable sets one: every block at least
// that large (a session's decoder memory) then has its own mapping, given back
// to the system when it is freed. Left to itself glibc raises the threshold to
// the size of each such block freed, so after the first session closes the
// next ones are carved from the thread arenas, where small live blocks keep
// their pages resident after those sessions close (docs/benchmarks.md, Soak).
// Returns the threshold in effect, 0 when left to the environment. Call once,
// at start-up.
int FixMmapThreshold();

class EmbertServer {
 public:
  // Binds every address of config.listen ("host:port", port 0 picks one;
  // "unix:/path") and starts serving with health SERVING, and GET /metrics on
  // config.metrics_listen when it is set (rpc::DaemonServer). `model` must
  // outlive the server. UNAVAILABLE naming the address if one cannot be bound.
  static absl::StatusOr<std::unique_ptr<EmbertServer>> Start(const ServerConfig& config,
                                                             const model::Model& model);
  ~EmbertServer();  // Shutdown(0) if not done

  // The addresses actually bound, in config.listen order (TCP ports resolved).
  const std::vector<std::string>& addresses() const { return daemon_.addresses(); }
  // The bound metrics address ("host:port", port resolved); "" when metrics are off.
  std::string metrics_address() const { return daemon_.metrics_address(); }

  // Health NOT_SERVING, stop accepting calls, let in-flight calls finish
  // (those still running after `grace` are cancelled), run queued steps,
  // stop the reaper (rpc::ShutdownInTwoPhases), sync the state_dir, then the
  // metrics endpoint. Returns how many calls were still unanswered when
  // `grace` ran out (0: every call was answered; a second call returns 0).
  // Idempotent.
  int Shutdown(absl::Duration grace) { return daemon_.Shutdown(grace); }

  AgentService& service() { return *service_; }
  rpc::DaemonServer& daemon() { return daemon_; }

  // Re-reads auth_tokens_file (SIGHUP): open sessions stay with their
  // tenants. The file's error, the old table kept, when it does not parse;
  // FAILED_PRECONDITION when the server takes no tokens.
  absl::Status ReloadTokens(int* tenants = nullptr) { return daemon_.ReloadTokens(tenants); }

 private:
  EmbertServer();
  void StartPeriodicWork(const ServerConfig& config, const model::Model& model);

  std::unique_ptr<AgentService> service_;
  rpc::DaemonServer daemon_;  // serves service_: stopped and destroyed first
};

}  // namespace embert::server

#endif  // EMBERT_SERVER_SERVER_H_
