// What embertd and embert-sim share at the gRPC edge: unguessable ids for the
// sessions and episodes they hold, how their servers start listening, the
// thread that drops what has been idle too long, and the gate their calls pass
// so that shutdown answers every call it has taken.
#ifndef EMBERT_RPC_SERVER_SUPPORT_H_
#define EMBERT_RPC_SERVER_SUPPORT_H_

#include <grpcpp/server_builder.h>
#include <grpcpp/server_context.h>
#include <grpcpp/support/server_callback.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"
#include "embert/rpc/auth.h"

namespace embert::rpc {

// 32 lower-case hex digits from 128 bits of the kernel's CSPRNG (getrandom).
std::string NewRandomId();

// absl::Status -> grpc::Status, code for code (the numbering is the same).
grpc::Status ToGrpcStatus(const absl::Status& status);

// Turns on gRPC's health service and server reflection for every server built
// afterwards; call it before constructing the ServerBuilder (the reflection
// plugin is picked up by the builder's constructor).
void EnableHealthAndReflection();

// A started server and the addresses it actually serves: TCP addresses with
// their bound port (so ":0" becomes the chosen one), unix: as given.
struct StartedServer {
  std::unique_ptr<grpc::Server> server;
  std::vector<std::string> addresses;
};

// How a daemon's listeners are secured (both daemons' keys of the same names).
struct ListenSecurity {
  // PEM files. tls_cert and tls_key together turn TLS on for every TCP address
  // (Unix sockets stay plaintext: their file mode guards them); tls_client_ca
  // also requires and verifies a client certificate signed by it (mutual TLS).
  std::string tls_cert, tls_key, tls_client_ca;
  // Unix sockets are created with mode 0660, owned by this group when set.
  std::string unix_socket_group;
  // Whether calls need a token (auth_tokens_file): only for the start-up
  // warning about a non-loopback TCP address with neither TLS nor tokens.
  bool tokens = false;

  bool tls() const { return !tls_cert.empty(); }
  // INVALID_ARGUMENT naming the key: a cert without its key or the reverse,
  // a client CA without a cert, a file that cannot be read, an unknown group.
  absl::Status Validate() const;
};

// Adds every `listen` address ("host:port" or "unix:/path") and the large Unix
// send buffer (socket_buffers.h) to `builder`, which already holds the caller's
// services and limits, secured as `security` says (TLS on TCP addresses; Unix
// sockets chmod 0660 and chgrp'ed once bound; a warning logged for a TCP
// address other than loopback with neither TLS nor tokens), turns off the
// compressed encodings (gzip, deflate: a
// compressed request is refused with UNIMPLEMENTED before gRPC inflates it,
// which 1.51 does whole before the receive limit applies), builds and starts
// it and reports health SERVING. A unix: path where another server answers is
// refused, a socket file there that nobody answers on (a stale one) removed;
// TCP ports are bound without SO_REUSEPORT, so a port another server holds is
// refused too. UNAVAILABLE naming the address when one does not bind or is
// held (nothing keeps serving).
absl::StatusOr<StartedServer> StartServer(grpc::ServerBuilder& builder,
                                          const std::vector<std::string>& listen,
                                          const ListenSecurity& security = {});

// Calls `tick` every `period` on a thread of its own until Stop() (the idle
// session and episode reapers). The first call comes one period after start.
class PeriodicThread {
 public:
  PeriodicThread(absl::Duration period, std::function<void()> tick);
  ~PeriodicThread();  // Stop()
  PeriodicThread(const PeriodicThread&) = delete;
  PeriodicThread& operator=(const PeriodicThread&) = delete;

  // Returns once no tick runs or will run again. Idempotent; not from a tick.
  void Stop();

 private:
  absl::Notification stop_;
  std::thread thread_;
};

// What a call keeps until gRPC reports it done (the reactor's OnDone), such as
// its parsed request and its response (parsed_call.h).
class CallState {
 public:
  virtual ~CallState() = default;
};

// Counts the unary calls a service has taken from arrival until gRPC reports
// the reply sent (the reactor's OnDone), for a shutdown in two phases:
//
//   gate.Refuse();                          // take nothing new ...
//   gate.AwaitIdle(deadline);               // ... and answer what was taken
//   server->Shutdown(deadline);             // only then GOAWAY and close
//
// grpc::Server::Shutdown alone closes a connection as soon as its last call is
// answered, and a client that still had replies to read then lost them
// ("Broken pipe"). After AwaitIdle, gRPC's graceful GOAWAY waits for the
// client's ping acknowledgement, which the client sends only after reading
// every reply before it. Thread-safe; it must outlive the server's calls.
class CallGate {
 public:
  explicit CallGate(std::string server_name);
  CallGate(const CallGate&) = delete;
  CallGate& operator=(const CallGate&) = delete;

  // The reactor for a new call, which owns `state` (may be null) until its
  // OnDone. `*admitted` is OK, and the call counts as in flight until its
  // OnDone; or, after Refuse(), UNAVAILABLE ("<server> is shutting down ..."):
  // the caller finishes the call with it instead of doing the work, and it is
  // not counted (a client that keeps calling cannot hold the shutdown up).
  grpc::ServerUnaryReactor* Open(absl::Status* admitted, std::unique_ptr<CallState> state = nullptr);

  // Turns new calls away from now on. Idempotent.
  void Refuse();

  // Waits until no admitted call is in flight or `deadline`; true when none is.
  bool AwaitIdle(absl::Time deadline);

  // After Refuse(): waits until no call has been turned away for `quiet` (or
  // since Refuse()), or `deadline`; true when it was quiet.
  bool AwaitQuiet(absl::Duration quiet, absl::Time deadline);

  int in_flight() const;
  int64_t refused() const;  // calls turned away since Refuse()

  // From now on calls must carry a token `auth` knows (nullptr: none needed).
  // Set before serving; `auth` must outlive the calls.
  void RequireTokens(const Authenticator* auth) { auth_ = auth; }
  // The tenant of a call: auth's answer for its metadata, or "" when no
  // tokens are needed.
  absl::StatusOr<std::string> Authenticate(const grpc::CallbackServerContext& context) const;

 private:
  class Reactor;
  void Close();

  const std::string server_name_;
  const Authenticator* auth_ = nullptr;
  mutable absl::Mutex mu_;
  int in_flight_ ABSL_GUARDED_BY(mu_) = 0;
  bool refusing_ ABSL_GUARDED_BY(mu_) = false;
  absl::Time last_refusal_ ABSL_GUARDED_BY(mu_);  // Refuse() or the latest call turned away
  int64_t refused_ ABSL_GUARDED_BY(mu_) = 0;
};

// The two phases, logged: health NOT_SERVING, `gate` refuses new calls with
// UNAVAILABLE (event=draining), the calls taken are answered
// (event=calls_drained all_answered=...) and the gate keeps refusing until no
// call has come for kShutdownQuiet, at most kShutdownQuietMax (event=quiet):
// gRPC 1.51 answers a call that reaches it once its own shutdown has begun
// with CANCELLED, so clients are turned away with UNAVAILABLE first. Then
// `server` sends GOAWAY and closes its connections within what is left of
// `grace` (event=connections_closed). Returns how many calls taken were still
// unanswered when `grace` ran out (0: all were answered); gRPC cancels them.
inline constexpr absl::Duration kShutdownQuiet = absl::Milliseconds(100);
inline constexpr absl::Duration kShutdownQuietMax = absl::Seconds(1);
int ShutdownInTwoPhases(grpc::Server& server, CallGate& gate, absl::Duration grace);

}  // namespace embert::rpc

#endif  // EMBERT_RPC_SERVER_SUPPORT_H_
