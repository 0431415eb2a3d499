#include "embert/rpc/metrics_endpoint.h"

#include <sys/socket.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "httplib.h"

namespace embert::rpc {
namespace {

// scrapes are rare and small: two threads, whatever the machine's cores
constexpr int kServingThreads = 2;
constexpr int kConnectionTimeoutSeconds = 1;

absl::Status NotHostPort(std::string_view key, std::string_view address, std::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(std::string(key), " = \"", std::string(address),
                                                 "\" is not HOST:PORT (", std::string(why),
                                                 "), e.g. 127.0.0.1:9464 or [::1]:9464"));
}

std::string JoinHostPort(const std::string& host, int port) {
  return host.find(':') != std::string::npos ? absl::StrCat("[", host, "]:", port)
                                             : absl::StrCat(host, ":", port);
}

}  // namespace

absl::StatusOr<HostPort> ParseHostPort(std::string_view key, std::string_view address) {
  const size_t colon = address.rfind(':');
  if (colon == std::string_view::npos) return NotHostPort(key, address, "no ':PORT'");
  std::string_view host = address.substr(0, colon);
  const std::string_view port_text = address.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  } else if (host.find(':') != std::string_view::npos) {
    return NotHostPort(key, address, "an IPv6 host needs brackets");
  }
  if (host.empty()) return NotHostPort(key, address, "no host; 0.0.0.0 serves every interface");
  int port = -1;
  const bool digits = !port_text.empty() && port_text.size() <= 5 &&
                      port_text.find_first_not_of("0123456789") == std::string_view::npos;
  if (digits) std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (!digits || port > 65535) {
    return NotHostPort(key, address, "the port must be 0..65535");
  }
  return HostPort{std::string(host), port};
}

struct MetricsEndpoint::Impl {
  httplib::Server http;
  std::thread thread;
};

MetricsEndpoint::MetricsEndpoint(std::unique_ptr<Impl> impl, std::string address)
    : impl_(std::move(impl)), address_(std::move(address)) {}

MetricsEndpoint::~MetricsEndpoint() { Stop(); }

absl::StatusOr<std::unique_ptr<MetricsEndpoint>> MetricsEndpoint::Start(std::string_view address,
                                                                        const MetricRegistry& registry) {
  absl::StatusOr<HostPort> where = ParseHostPort("metrics_listen", address);
  if (!where.ok()) return where.status();
  auto impl = std::make_unique<Impl>();
  httplib::Server& http = impl->http;
  // httplib's default adds SO_REUSEPORT, with which a second daemon would share the port
  http.set_socket_options([](int fd) {
    int yes = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  http.new_task_queue = [] { return new httplib::ThreadPool(kServingThreads); };
  // an idle or slow connection holds a serving thread, and Stop() waits for it, this long at most
  http.set_keep_alive_timeout(kConnectionTimeoutSeconds);
  http.set_read_timeout(kConnectionTimeoutSeconds);
  http.set_write_timeout(kConnectionTimeoutSeconds);
  http.Get("/metrics", [&registry](const httplib::Request&, httplib::Response& res) {
    res.set_content(registry.TextFormat(), std::string(kMetricsContentType));
  });
  errno = 0;
  const int port = where->port == 0 ? http.bind_to_any_port(where->host)
                                    : (http.bind_to_port(where->host, where->port) ? where->port : -1);
  if (port <= 0) {
    const int err = errno;
    return absl::UnavailableError(
        absl::StrCat("cannot listen for metrics on '", std::string(address), "'",
                     err != 0 ? absl::StrCat(": ", std::strerror(err))
                              : std::string(" (the host does not resolve to a local address)"),
                     "; choose a free port or leave metrics_listen empty"));
  }
  impl->thread = std::thread([&http] { http.listen_after_bind(); });
  // Stop() before the loop runs would be lost: wait until it does
  const absl::Time deadline = absl::Now() + absl::Seconds(5);
  while (!http.is_running() && absl::Now() < deadline) absl::SleepFor(absl::Milliseconds(1));
  if (!http.is_running()) {
    http.stop();
    impl->thread.join();
    return absl::InternalError(
        absl::StrCat("the metrics endpoint on '", std::string(address), "' did not start"));
  }
  return std::unique_ptr<MetricsEndpoint>(
      new MetricsEndpoint(std::move(impl), JoinHostPort(where->host, port)));
}

void MetricsEndpoint::Stop() {
  if (impl_ == nullptr || !impl_->thread.joinable()) return;
  impl_->http.stop();
  impl_->thread.join();
}

}  // namespace embert::rpc
