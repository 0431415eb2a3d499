// The serving skeleton both daemons share: the tokens file, GET /metrics, the
// gRPC server with health and reflection on every listen address
// (StartServer), periodic threads (the idle reapers, the syncer), the
// two-phase shutdown (ShutdownInTwoPhases) with the daemon's own steps in
// between, and the process around it: the signals, the ready file and the
// exit codes.
//
//   DaemonServer daemon({/*drained=*/[&] { queue.Stop(); }, /*stopped=*/{}});
//   daemon.LoadTokens(config.auth_tokens_file);
//   daemon.Serve(config.Serving(), {&service, &service.calls(), &metrics, {}});
//   daemon.Every(absl::Milliseconds(250), [&] { service.ExpireIdle(); });
//   ...
//   daemon.Shutdown(absl::Seconds(30));
#ifndef EMBERT_RPC_DAEMON_SERVER_H_
#define EMBERT_RPC_DAEMON_SERVER_H_

#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "embert/rpc/auth.h"
#include "embert/rpc/exit_codes.h"
#include "embert/rpc/metrics.h"
#include "embert/rpc/metrics_endpoint.h"
#include "embert/rpc/server_support.h"

namespace embert::rpc {

// What a daemon's server takes from its config (the keys of the same names).
struct ServeSettings {
  std::vector<std::string> listen;  // "unix:/path", "host:port" (port 0 picks one)
  ListenSecurity security;          // `tokens` is the runner's: set from auth_tokens_file
  std::string auth_tokens_file;     // tenants and their tokens' digests (auth.h); "" = no tokens
  std::string metrics_listen;       // "HOST:PORT" serving GET /metrics (port 0 picks one); "" = off

  // INVALID_ARGUMENT naming the key: the security's errors, a metrics_listen
  // that is not HOST:PORT. (The listen addresses are each daemon's to check.)
  absl::Status Validate() const;
};

// What a daemon serves. Everything must outlive the DaemonServer.
struct ServedService {
  grpc::Service* service = nullptr;
  CallGate* calls = nullptr;  // the service's gate: tokens and shutdown go through it
  const MetricRegistry* metrics = nullptr;
  // message limits, channel arguments: applied to the builder before the service
  std::function<void(grpc::ServerBuilder&)> configure;
};

// The daemon's own steps of a shutdown; either may be empty.
struct ShutdownSteps {
  std::function<void()> drained;  // the calls taken are answered: stop the work queues
  std::function<void()> stopped;  // the periodic threads have stopped: the last writes
};

// Not thread-safe: one thread starts it and shuts it down; ReloadTokens may
// run beside the calls.
class DaemonServer {
 public:
  explicit DaemonServer(ShutdownSteps steps = {});
  ~DaemonServer();  // Shutdown(0) if not done
  DaemonServer(const DaemonServer&) = delete;
  DaemonServer& operator=(const DaemonServer&) = delete;

  // Loads `auth_tokens_file` when it is not empty (auth.h); its error if it
  // cannot be read or parsed. Before Serve.
  absl::Status LoadTokens(const std::string& auth_tokens_file);

  // GET /metrics on settings.metrics_listen when set, then the gRPC server:
  // the tokens required by served.calls, served.configure applied, the
  // service, health and reflection on every settings.listen address, health
  // SERVING (StartServer). The first error, naming the address; what started
  // before it is stopped by Shutdown.
  absl::Status Serve(const ServeSettings& settings, const ServedService& served);

  // Calls `tick` every `period` on a thread of its own until Shutdown.
  void Every(absl::Duration period, std::function<void()> tick);

  // The calls taken answered within `grace` (ShutdownInTwoPhases, when
  // serving), steps.drained, the periodic threads stopped, steps.stopped,
  // the metrics endpoint stopped. Returns how many calls were still
  // unanswered when `grace` ran out (0: all were; a second call returns 0).
  int Shutdown(absl::Duration grace);

  // Re-reads the tokens file (SIGHUP): what tenants hold stays theirs. The
  // file's error, the old table kept, when it does not parse;
  // FAILED_PRECONDITION when the server takes no tokens.
  absl::Status ReloadTokens(int* tenants = nullptr);

  // The addresses bound, in settings.listen order, TCP ports resolved.
  const std::vector<std::string>& addresses() const { return addresses_; }
  // The bound metrics address ("host:port", port resolved); "" when off.
  std::string metrics_address() const { return metrics_ != nullptr ? metrics_->address() : ""; }

 private:
  const ShutdownSteps steps_;
  std::unique_ptr<Authenticator> auth_;
  CallGate* calls_ = nullptr;
  std::unique_ptr<MetricsEndpoint> metrics_;
  std::unique_ptr<grpc::Server> server_;
  std::vector<std::string> addresses_;
  std::vector<std::unique_ptr<PeriodicThread>> periodic_;
  bool shut_down_ = false;
};

// Blocks SIGTERM, SIGINT and SIGHUP in the calling thread and every thread
// it starts afterwards, so that only sigwait() takes them; call it first.
sigset_t BlockDaemonSignals();

// Writes the addresses, one a line, to `path` whole (a temporary renamed),
// so that a watcher never reads half a file. The error names the path.
absl::Status WriteReadyFile(const std::string& path, const std::vector<std::string>& addresses);

// Waits for the signals of BlockDaemonSignals: SIGHUP reloads the tokens
// (event=tokens_reloaded, or tokens_reload_failed), SIGTERM or SIGINT shuts
// `daemon` down with `grace_s` (event=shutdown_started, shutdown_done).
// Returns kExitOk when every call was answered, else kExitUnanswered (exit_codes.h).
int ServeUntilSignalled(const sigset_t& signals, DaemonServer& daemon, int grace_s);

}  // namespace embert::rpc

#endif  // EMBERT_RPC_DAEMON_SERVER_H_
