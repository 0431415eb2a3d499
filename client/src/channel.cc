#include "embert/client/channel.h"

#include <grpcpp/support/client_interceptor.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "embert/rpc/server_support.h"
#include "embert/rpc/socket_buffers.h"

namespace embert::client {
namespace {

ChannelSecurity& DefaultSecurity() {
  static ChannelSecurity* security = new ChannelSecurity();
  return *security;
}

// Adds `authorization: Bearer TOKEN` to every call's initial metadata.
class TokenInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit TokenInterceptor(const std::string& value) : value_(value) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->insert({"authorization", value_});
    }
    methods->Proceed();
  }

 private:
  const std::string& value_;  // the factory's, which the channel keeps
};

class TokenInterceptorFactory final : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit TokenInterceptorFactory(const std::string& token) : value_("Bearer " + token) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(grpc::experimental::ClientRpcInfo*) override {
    return new TokenInterceptor(value_);
  }

 private:
  const std::string value_;
};

absl::StatusOr<std::string> ReadPem(const char* flag, const std::string& path) {
  if (path.empty()) return std::string();
  std::ifstream in(path);
  if (!in) return absl::InvalidArgumentError(absl::StrCat(flag, ": cannot read '", path, "'"));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> Credentials(const ChannelSecurity& security,
                                                                      bool is_unix) {
  if (is_unix || !security.tls()) return grpc::InsecureChannelCredentials();
  if (security.tls_cert.empty() != security.tls_key.empty()) {
    return absl::InvalidArgumentError(
        "--tls-cert and --tls-key go together (the client's certificate and key)");
  }
  grpc::SslCredentialsOptions options;
  absl::StatusOr<std::string> ca = ReadPem("--tls-ca", security.tls_ca);
  if (!ca.ok()) return ca.status();
  absl::StatusOr<std::string> cert = ReadPem("--tls-cert", security.tls_cert);
  if (!cert.ok()) return cert.status();
  absl::StatusOr<std::string> key = ReadPem("--tls-key", security.tls_key);
  if (!key.ok()) return key.status();
  options.pem_root_certs = *ca;
  options.pem_cert_chain = *cert;
  options.pem_private_key = *key;
  return grpc::SslCredentials(options);
}

}  // namespace

void SetDefaultChannelSecurity(ChannelSecurity security) { DefaultSecurity() = std::move(security); }

const ChannelSecurity& DefaultChannelSecurity() { return DefaultSecurity(); }

absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(const std::string& address,
                                                           const ChannelOptions& options) {
  bool is_unix = address.rfind("unix:", 0) == 0;
  bool is_uri = address.find("://") != std::string::npos;
  if (is_unix ? address.size() <= 5 : (!is_uri && address.rfind(':') == std::string::npos)) {
    return absl::InvalidArgumentError(
        absl::StrCat("address '", address, "' is neither host:port nor unix:/path"));
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_receive_message_bytes);
  args.SetMaxSendMessageSize(options.max_send_message_bytes);
  // a full-size panorama (~0.75 MB) fits the first flow-control window
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4 << 20);
  // a panorama in one write on Unix sockets, as on TCP loopback (socket_buffers.h)
  rpc::SetUnixSendBuffer(&args);
  if (options.own_connection) args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  // a restarted daemon is reached again within a fraction of a second, not gRPC's default 1 s to
  // 120 s; the minimum stays gRPC's 20 s, which is also how long one connection attempt may take
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
  const ChannelSecurity& security =
      options.security != nullptr ? *options.security : DefaultChannelSecurity();
  absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> credentials = Credentials(security, is_unix);
  if (!credentials.ok()) return credentials.status();
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> interceptors;
  if (!security.token.empty())
    interceptors.push_back(std::make_unique<TokenInterceptorFactory>(security.token));
  return grpc::experimental::CreateCustomChannelWithInterceptors(address, *credentials, args,
                                                                 std::move(interceptors));
}

absl::Status WaitConnected(const std::shared_ptr<grpc::Channel>& channel, const std::string& address,
                           absl::Duration timeout) {
  if (channel->WaitForConnected(absl::ToChronoTime(absl::Now() + timeout))) {
    return absl::OkStatus();
  }
  return absl::UnavailableError(
      absl::StrCat("cannot connect to '", address, "' within ", absl::FormatDuration(timeout)));
}

std::string DefaultServerAddress() {
  const char* env = std::getenv("EMBERT_SERVER");
  return env != nullptr && *env != '\0' ? env : kDefaultServerAddress;
}

std::string DefaultSimAddress() {
  const char* env = std::getenv("EMBERT_SIM");
  return env != nullptr && *env != '\0' ? env : kDefaultSimAddress;
}

void SetSessionKey(grpc::ClientContext* ctx, const std::string& id) {
  if (!id.empty()) ctx->AddMetadata(kSessionKeyMetadata, id);
}

void ProposeSessionId(grpc::ClientContext* ctx, std::string* id) {
  *id = rpc::NewRandomId();
  SetSessionKey(ctx, *id);
}

grpc::Status CallWithRetries(const RetryPolicy& policy, absl::Duration timeout,
                             const std::function<grpc::Status(grpc::ClientContext*)>& call, int* retries,
                             const std::string& session_key) {
  const absl::Time give_up = absl::Now() + policy.budget;
  absl::Duration backoff = policy.initial_backoff;
  for (int attempt = 0;; ++attempt) {
    grpc::ClientContext ctx;
    // a retry waits for the daemon to come back instead of failing fast, within what is left
    // of the budget
    const absl::Time deadline = absl::Now() + timeout;
    ctx.set_deadline(
        absl::ToChronoTime(attempt > 0 ? std::min(deadline, std::max(give_up, absl::Now())) : deadline));
    if (attempt > 0) ctx.set_wait_for_ready(true);
    SetSessionKey(&ctx, session_key);
    grpc::Status s = call(&ctx);
    if (!ShouldRetry(s.error_code(), absl::Now(), backoff, give_up)) return s;  // the last attempt's status
    absl::SleepFor(backoff);
    backoff = std::min(2 * backoff, policy.max_backoff);
    if (retries != nullptr) ++*retries;
  }
}

absl::Status FromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

bool ShouldRetry(grpc::StatusCode code, absl::Time now, absl::Duration backoff, absl::Time give_up) {
  const bool transient = code == grpc::StatusCode::UNAVAILABLE || code == grpc::StatusCode::DEADLINE_EXCEEDED;
  return transient && now + backoff < give_up;
}

absl::Status NamedStatus(absl::string_view service, const grpc::Status& status) {
  absl::Status a = FromGrpcStatus(status);
  if (a.ok()) return a;
  if (a.code() == absl::StatusCode::kUnavailable || a.code() == absl::StatusCode::kDeadlineExceeded) {
    return absl::Status(a.code(), absl::StrCat(service, " is unreachable or went away: ", a.message()));
  }
  return absl::Status(a.code(), absl::StrCat(service, ": ", a.message()));
}

absl::Status TimedCall(absl::string_view service, const RetryPolicy& policy, absl::Duration timeout,
                       const std::function<grpc::Status(grpc::ClientContext*)>& call, double* ms,
                       int* retries, const std::string& session_key) {
  const absl::Time t0 = absl::Now();
  grpc::Status s = CallWithRetries(policy, timeout, call, retries, session_key);
  if (ms != nullptr) *ms += absl::ToDoubleMilliseconds(absl::Now() - t0);
  return NamedStatus(service, s);
}

}  // namespace embert::client
