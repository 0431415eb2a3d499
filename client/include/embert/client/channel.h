// A gRPC channel to embertd or embert-sim from an address as users write it.
#ifndef EMBERT_CLIENT_CHANNEL_H_
#define EMBERT_CLIENT_CHANNEL_H_

#include <grpcpp/grpcpp.h>

#include <functional>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"

namespace embert::client {

// How a channel proves who it talks to and who it is (docs/operations.md, Security).
struct ChannelSecurity {
  // PEM files. Any of them turns TLS on for TCP addresses (Unix sockets stay
  // plaintext, as the daemons serve them): tls_ca verifies the server (the
  // system's roots when empty), tls_cert and tls_key are the client's own
  // certificate for mutual TLS.
  std::string tls_ca, tls_cert, tls_key;
  // Sent as `authorization: Bearer TOKEN` on every call when not empty.
  std::string token;

  bool tls() const { return !tls_ca.empty() || !tls_cert.empty() || !tls_key.empty(); }
};

// What every channel of this process uses unless its options say otherwise:
// `embert`'s main sets it once from --token/--tls-ca/--tls-cert/--tls-key
// ($EMBERT_TOKEN, $EMBERT_TLS_CA, $EMBERT_TLS_CERT, $EMBERT_TLS_KEY).
void SetDefaultChannelSecurity(ChannelSecurity security);
const ChannelSecurity& DefaultChannelSecurity();

struct ChannelOptions {
  int max_receive_message_bytes = 64 << 20;  // observations with PNG frames are large
  int max_send_message_bytes = 64 << 20;
  // a connection of its own instead of one shared by equal channels in this process
  bool own_connection = false;
  // null: DefaultChannelSecurity()
  const ChannelSecurity* security = nullptr;
};

// Accepts "unix:/path" (also "unix:///path"), "host:port", "[v6]:port" and any
// gRPC target URI ("dns:///host:port"). INVALID_ARGUMENT for an address with
// neither a unix: prefix nor a port, or a TLS file that cannot be read.
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const std::string& address,
                                                           const ChannelOptions& options = {});

// Waits until the channel is connected; UNAVAILABLE naming the address after `timeout`.
absl::Status WaitConnected(const std::shared_ptr<grpc::Channel>& channel, const std::string& address,
                           absl::Duration timeout);

// The daemons' own default addresses, so that `embertd &` and `embert-sim serve &`
// started with no address flags are what the client reaches: $EMBERT_SERVER
// (else embertd's 127.0.0.1:50051) and $EMBERT_SIM (else embert-sim's 127.0.0.1:50061).
inline constexpr char kDefaultServerAddress[] = "127.0.0.1:50051";
inline constexpr char kDefaultSimAddress[] = "127.0.0.1:50061";
std::string DefaultServerAddress();
std::string DefaultSimAddress();

// How a client retries a call that may not have been answered: UNAVAILABLE
// and DEADLINE_EXCEEDED (a daemon restarting, a connection lost), with capped
// exponential backoff, until `budget` has passed since the first attempt.
// Retried attempts wait for the channel to reconnect (wait_for_ready).
struct RetryPolicy {
  absl::Duration initial_backoff = absl::Milliseconds(100);
  absl::Duration max_backoff = absl::Seconds(2);
  absl::Duration budget = absl::Seconds(60);  // zero: no retries
};

// The request metadata that carries the id of the session (embertd) or the
// episode (embert-sim) a call is about, so that a layer-7 balancer keeps all
// of one session's calls on one replica (docs/api.md, "Session key").
inline constexpr char kSessionKeyMetadata[] = "x-embert-session";

// Adds `x-embert-session: id` to the call's metadata; nothing when `id` is empty.
void SetSessionKey(grpc::ClientContext* ctx, const std::string& id);

// For one attempt of a CreateSession or CreateEpisode: a fresh id (128 random
// bits, 32 lower-case hex digits) into the request's *id, and as the call's
// x-embert-session, so that a balancer places the creation on the replica the
// later calls go to. Fresh each attempt: an id that hashes to a replica that
// is down is not waited for, and a duplicate that a lost answer left behind
// expires after its idle timeout.
void ProposeSessionId(grpc::ClientContext* ctx, std::string* id);

// Runs `call` with a fresh context whose deadline is `timeout` after each
// attempt starts, retrying as `policy` says; `*retries` (when given) grows
// by the attempts after the first; every attempt carries `session_key`
// (SetSessionKey). Only for calls that are safe to repeat (Step and Act with
// their index, reads, creations that propose a fresh id each attempt).
grpc::Status CallWithRetries(const RetryPolicy& policy, absl::Duration timeout,
                             const std::function<grpc::Status(grpc::ClientContext*)>& call,
                             int* retries = nullptr, const std::string& session_key = "");

// CallWithRetries' decision after an attempt that ended with `code` at
// `now`: another attempt after `backoff` when the code is UNAVAILABLE or
// DEADLINE_EXCEEDED and that attempt would start before `give_up`.
bool ShouldRetry(grpc::StatusCode code, absl::Time now, absl::Duration backoff, absl::Time give_up);

// A policy that makes one attempt.
inline RetryPolicy NoRetries() {
  RetryPolicy p;
  p.budget = absl::ZeroDuration();
  return p;
}

// grpc::Status -> absl::Status, code for code.
absl::Status FromGrpcStatus(const grpc::Status& status);

// An RPC's status with the service that gave it named: "embert-sim: ...", or
// "embertd is unreachable or went away: ..." for UNAVAILABLE and
// DEADLINE_EXCEEDED; the code is kept. OK stays OK.
absl::Status NamedStatus(absl::string_view service, const grpc::Status& status);

// One call of the episode loop and the commands: CallWithRetries, its
// client-observed milliseconds (retries and backoff included) added to *ms
// when given, its error as NamedStatus(service, ...).
absl::Status TimedCall(absl::string_view service, const RetryPolicy& policy, absl::Duration timeout,
                       const std::function<grpc::Status(grpc::ClientContext*)>& call, double* ms = nullptr,
                       int* retries = nullptr, const std::string& session_key = "");

}  // namespace embert::client

#endif  // EMBERT_CLIENT_CHANNEL_H_
