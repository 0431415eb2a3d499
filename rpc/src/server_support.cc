#include "embert/rpc/server_support.h"

#include <grp.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <sys/random.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embert/rpc/socket_buffers.h"
#include "spdlog/spdlog.h"

namespace embert::rpc {

std::string NewRandomId() {
  unsigned char bytes[16];
  size_t got = 0;
  while (got < sizeof(bytes)) {
    ssize_t n = getrandom(bytes + got, sizeof(bytes) - got, 0);
    if (n < 0 && errno == EINTR) continue;
    // getrandom on Linux >= 3.17 does not fail for 16 bytes once the pool is ready
    if (n < 0) std::abort();
    got += static_cast<size_t>(n);
  }
  static const char kHex[] = "0123456789abcdef";
  std::string id(32, '0');
  for (int i = 0; i < 16; ++i) {
    id[2 * i] = kHex[bytes[i] >> 4];
    id[2 * i + 1] = kHex[bytes[i] & 15];
  }
  return id;
}

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

namespace {

// The file of a "unix:" address ("unix:/p" and "unix:///p" are /p); "" for others.
std::string UnixSocketPath(const std::string& address) {
  if (address.rfind("unix:", 0) != 0) return "";
  std::string path = address.substr(5);
  if (path.rfind("//", 0) == 0) path = path.substr(2);
  return path;
}

// gRPC removes whatever socket file is at a unix: address before it binds, and the file again
// when it stops: a second server took a live one's path over and then deleted it. Refuses a
// path where a server answers; removes a socket file where none does (a stale one).
absl::Status ClaimUnixSocketPath(const std::string& address) {
  const std::string path = UnixSocketPath(address);
  struct stat st;
  if (path.empty() || lstat(path.c_str(), &st) != 0 || !S_ISSOCK(st.st_mode)) return absl::OkStatus();
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof(addr.sun_path)) return absl::OkStatus();  // gRPC refuses it itself
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    return absl::UnavailableError(absl::StrCat("cannot check '", address, "': ", std::strerror(errno)));
  const int rc = connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr));
  const int err = errno;
  close(fd);
  if (rc == 0 || err != ECONNREFUSED) {
    // connected, or a listener whose backlog is full (EAGAIN), or one we may not reach
    return absl::UnavailableError(
        absl::StrCat("cannot listen on '", address, "': another server is listening on that socket (",
                     rc == 0 ? std::string("a connection to it succeeded") : std::string(std::strerror(err)),
                     "); stop it or choose another path"));
  }
  if (unlink(path.c_str()) != 0 && errno != ENOENT) {
    return absl::UnavailableError(
        absl::StrCat("cannot remove the stale socket of '", address, "': ", std::strerror(errno)));
  }
  spdlog::info("event=stale_socket_removed path={}", path);
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadPem(const char* key, const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::InvalidArgumentError(absl::StrCat(key, ": cannot read '", path, "'"));
  std::stringstream ss;
  ss << in.rdbuf();
  if (ss.str().find("-----BEGIN ") == std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat(key, ": '", path, "' is not a PEM file"));
  }
  return ss.str();
}

// gRPC's TLS credentials for TCP listeners: the server's certificate chain and key, and with a
// client CA, mutual TLS (a client without a certificate signed by it is refused at the handshake).
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> TlsCredentials(const ListenSecurity& security) {
  absl::StatusOr<std::string> cert = ReadPem("tls_cert", security.tls_cert);
  if (!cert.ok()) return cert.status();
  absl::StatusOr<std::string> key = ReadPem("tls_key", security.tls_key);
  if (!key.ok()) return key.status();
  grpc::SslServerCredentialsOptions options(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  options.pem_key_cert_pairs.push_back({*key, *cert});
  if (!security.tls_client_ca.empty()) {
    absl::StatusOr<std::string> ca = ReadPem("tls_client_ca", security.tls_client_ca);
    if (!ca.ok()) return ca.status();
    options.pem_root_certs = *ca;
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

bool IsLoopback(const std::string& address) {
  const std::string host = address.substr(0, address.rfind(':'));
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "[::1]" || host == "::1";
}

absl::Status AddListeningPorts(grpc::ServerBuilder& builder, const std::vector<std::string>& listen,
                               const ListenSecurity& security, std::vector<int>* ports) {
  std::shared_ptr<grpc::ServerCredentials> tcp = grpc::InsecureServerCredentials();
  if (security.tls()) {
    absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> tls = TlsCredentials(security);
    if (!tls.ok()) return tls.status();
    tcp = *std::move(tls);
  }
  ports->assign(listen.size(), 0);
  for (size_t i = 0; i < listen.size(); ++i) {
    const bool is_unix = listen[i].rfind("unix:", 0) == 0;
    if (!is_unix && !security.tls() && !security.tokens && !IsLoopback(listen[i])) {
      spdlog::warn(
          "event=insecure_listener address={} note=\"plaintext and no tokens on a non-loopback address: "
          "anyone who reaches it can use every session; set tls_cert/tls_key and auth_tokens_file\"",
          listen[i]);
    }
    builder.AddListeningPort(listen[i], is_unix ? grpc::InsecureServerCredentials() : tcp, &(*ports)[i]);
  }
  return absl::OkStatus();
}

// Unix sockets: mode 0660 (gRPC binds them with the process umask), and the configured group.
absl::Status RestrictUnixSockets(const std::vector<std::string>& listen, const ListenSecurity& security) {
  gid_t gid = static_cast<gid_t>(-1);
  if (!security.unix_socket_group.empty()) {
    const group* g = getgrnam(security.unix_socket_group.c_str());
    if (g == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("unix_socket_group: no group '", security.unix_socket_group, "'"));
    }
    gid = g->gr_gid;
  }
  for (const std::string& address : listen) {
    const std::string path = UnixSocketPath(address);
    if (path.empty()) continue;
    if (gid != static_cast<gid_t>(-1) && chown(path.c_str(), static_cast<uid_t>(-1), gid) != 0) {
      return absl::PermissionDeniedError(absl::StrCat(
          "cannot give '", path, "' to group '", security.unix_socket_group, "': ", std::strerror(errno)));
    }
    if (chmod(path.c_str(), 0660) != 0) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot chmod 0660 '", path, "': ", std::strerror(errno)));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<std::string>> BoundAddresses(const std::vector<std::string>& listen,
                                                        const std::vector<int>& ports) {
  std::vector<std::string> bound;
  for (size_t i = 0; i < listen.size(); ++i) {
    const std::string& a = listen[i];
    if (ports[i] == 0) return absl::UnavailableError(absl::StrCat("cannot listen on '", a, "'"));
    bound.push_back(a.rfind("unix:", 0) == 0 ? a : absl::StrCat(a.substr(0, a.rfind(':')), ":", ports[i]));
  }
  return bound;
}

}  // namespace

absl::Status ListenSecurity::Validate() const {
  if (tls_cert.empty() != tls_key.empty()) {
    return absl::InvalidArgumentError(tls_cert.empty()
                                          ? "tls_key is set but tls_cert is not: TLS needs both"
                                          : "tls_cert is set but tls_key is not: TLS needs both");
  }
  if (!tls_client_ca.empty() && tls_cert.empty()) {
    return absl::InvalidArgumentError("tls_client_ca needs tls_cert and tls_key (mutual TLS is TLS first)");
  }
  for (const auto& [key, path] :
       {std::pair{"tls_cert", &tls_cert}, {"tls_key", &tls_key}, {"tls_client_ca", &tls_client_ca}}) {
    if (path->empty()) continue;
    if (absl::StatusOr<std::string> pem = ReadPem(key, *path); !pem.ok()) return pem.status();
  }
  if (!unix_socket_group.empty() && getgrnam(unix_socket_group.c_str()) == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat("unix_socket_group: no group '", unix_socket_group, "'"));
  }
  return absl::OkStatus();
}

void EnableHealthAndReflection() {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
}

absl::StatusOr<StartedServer> StartServer(grpc::ServerBuilder& builder,
                                          const std::vector<std::string>& listen,
                                          const ListenSecurity& security) {
  if (absl::Status s = security.Validate(); !s.ok()) return s;
  for (const std::string& address : listen) {
    if (absl::Status s = ClaimUnixSocketPath(address); !s.ok()) return s;
  }
  // without SO_REUSEPORT a second server on a TCP port fails to bind instead of sharing it
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  std::vector<int> ports;
  if (absl::Status s = AddListeningPorts(builder, listen, security, &ports); !s.ok()) return s;
  builder.SetOption(UnixSendBufferOption());
  // gRPC 1.51 inflates a compressed message whole before its receive limit applies (128 KB of
  // gzip held 128 MB): compressed requests are refused (UNIMPLEMENTED) before inflating
  builder.SetCompressionAlgorithmSupportStatus(GRPC_COMPRESS_DEFLATE, false);
  builder.SetCompressionAlgorithmSupportStatus(GRPC_COMPRESS_GZIP, false);
  StartedServer started;
  started.server = builder.BuildAndStart();
  if (started.server == nullptr) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on every address of [", absl::StrJoin(listen, ", "), "]"));
  }
  auto bound = BoundAddresses(listen, ports);
  if (!bound.ok()) {
    started.server->Shutdown();
    return bound.status();
  }
  started.addresses = std::move(*bound);
  if (absl::Status s = RestrictUnixSockets(listen, security); !s.ok()) {
    started.server->Shutdown();
    return s;
  }
  started.server->GetHealthCheckService()->SetServingStatus(true);
  return started;
}

PeriodicThread::PeriodicThread(absl::Duration period, std::function<void()> tick)
    : thread_([this, period, tick = std::move(tick)] {
        while (!stop_.WaitForNotificationWithTimeout(period)) tick();
      }) {}

PeriodicThread::~PeriodicThread() { Stop(); }

void PeriodicThread::Stop() {
  if (!stop_.HasBeenNotified()) stop_.Notify();
  if (thread_.joinable()) thread_.join();
}

class CallGate::Reactor final : public grpc::ServerUnaryReactor {
 public:
  // `gate` is null for a refused call, which is not counted
  Reactor(CallGate* gate, std::unique_ptr<CallState> state) : gate_(gate), state_(std::move(state)) {}
  void OnDone() override {
    state_.reset();
    if (gate_ != nullptr) gate_->Close();
    delete this;
  }

 private:
  CallGate* const gate_;
  std::unique_ptr<CallState> state_;
};

CallGate::CallGate(std::string server_name) : server_name_(std::move(server_name)) {}

grpc::ServerUnaryReactor* CallGate::Open(absl::Status* admitted, std::unique_ptr<CallState> state) {
  absl::MutexLock l(&mu_);
  if (refusing_) {
    *admitted =
        absl::UnavailableError(absl::StrCat(server_name_, " is shutting down and takes no new calls"));
    last_refusal_ = absl::Now();
    ++refused_;
    return new Reactor(nullptr, std::move(state));
  }
  *admitted = absl::OkStatus();
  ++in_flight_;
  return new Reactor(this, std::move(state));
}

absl::StatusOr<std::string> CallGate::Authenticate(const grpc::CallbackServerContext& context) const {
  if (auth_ == nullptr) return std::string();
  return auth_->Authenticate(context.client_metadata());
}

void CallGate::Close() {
  absl::MutexLock l(&mu_);
  --in_flight_;
}

void CallGate::Refuse() {
  absl::MutexLock l(&mu_);
  if (refusing_) return;
  refusing_ = true;
  last_refusal_ = absl::Now();
}

bool CallGate::AwaitQuiet(absl::Duration quiet, absl::Time deadline) {
  for (;;) {
    absl::Time quiet_at;
    {
      absl::MutexLock l(&mu_);
      quiet_at = last_refusal_ + quiet;
    }
    const absl::Time now = absl::Now();
    if (now >= quiet_at) return true;
    if (now >= deadline) return false;
    absl::SleepFor(std::min(quiet_at, deadline) - now);
  }
}

int64_t CallGate::refused() const {
  absl::MutexLock l(&mu_);
  return refused_;
}

bool CallGate::AwaitIdle(absl::Time deadline) {
  absl::MutexLock l(&mu_);
  auto idle = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return in_flight_ == 0; };
  return mu_.AwaitWithDeadline(absl::Condition(&idle), deadline);
}

int CallGate::in_flight() const {
  absl::MutexLock l(&mu_);
  return in_flight_;
}

int ShutdownInTwoPhases(grpc::Server& server, CallGate& gate, absl::Duration grace) {
  const absl::Time t0 = absl::Now();
  const absl::Time deadline = t0 + grace;
  auto ms = [t0] { return absl::ToDoubleMilliseconds(absl::Now() - t0); };
  server.GetHealthCheckService()->SetServingStatus(false);
  gate.Refuse();
  spdlog::info("event=draining in_flight={}", gate.in_flight());
  const bool answered = gate.AwaitIdle(deadline);
  const int unanswered = answered ? 0 : gate.in_flight();
  spdlog::info("event=calls_drained ms={:.1f} all_answered={} unanswered={}", ms(), answered, unanswered);
  // calls that reach gRPC once its shutdown has begun get CANCELLED from it: the gate turns
  // clients away with UNAVAILABLE until they have stopped calling
  const bool quiet = gate.AwaitQuiet(kShutdownQuiet, std::min(deadline, absl::Now() + kShutdownQuietMax));
  spdlog::info("event=quiet ms={:.1f} quiet={} refused={}", ms(), quiet, gate.refused());
  // gRPC's graceful GOAWAY waits up to ~5 s for an idle client's ping ack
  server.Shutdown(absl::ToChronoTime(deadline));
  spdlog::info("event=connections_closed ms={:.1f}", ms());
  return unanswered;
}

}  // namespace embert::rpc
