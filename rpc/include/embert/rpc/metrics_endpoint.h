// The HTTP endpoint a Prometheus server scrapes: GET /metrics answers a
// MetricRegistry's text format (content-type "text/plain; version=0.0.4");
// every other path is 404. Served by cpp-httplib on two threads of its own.
//
//   auto endpoint = MetricsEndpoint::Start("127.0.0.1:0", registry);
//   spdlog::info("event=metrics_listening address={}", (*endpoint)->address());
#ifndef EMBERT_RPC_METRICS_ENDPOINT_H_
#define EMBERT_RPC_METRICS_ENDPOINT_H_

#include <memory>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "embert/rpc/metrics.h"

namespace embert::rpc {

inline constexpr std::string_view kMetricsContentType = "text/plain; version=0.0.4";

struct HostPort {
  std::string host;  // "127.0.0.1", "0.0.0.0", "::1" (no brackets), "localhost"
  int port = 0;      // 0: the kernel picks one
};

// Parses "HOST:PORT" or "[IPV6]:PORT" (PORT 0..65535). INVALID_ARGUMENT
// naming `key` and the value otherwise.
absl::StatusOr<HostPort> ParseHostPort(std::string_view key, std::string_view address);

class MetricsEndpoint {
 public:
  // Binds `address` (ParseHostPort; port 0 picks a free one) without
  // SO_REUSEPORT, so a port another process holds is refused, and serves
  // `registry`, which must outlive the endpoint. INVALID_ARGUMENT for an
  // address that is not HOST:PORT; UNAVAILABLE naming it when it cannot be
  // bound.
  static absl::StatusOr<std::unique_ptr<MetricsEndpoint>> Start(std::string_view address,
                                                                const MetricRegistry& registry);
  ~MetricsEndpoint();  // Stop()
  MetricsEndpoint(const MetricsEndpoint&) = delete;
  MetricsEndpoint& operator=(const MetricsEndpoint&) = delete;

  // The bound address, "host:port" with the port resolved ("[::1]:port" for IPv6).
  const std::string& address() const { return address_; }

  // Closes the socket and joins the threads; a scrape in progress finishes
  // first, and a connection that sends nothing is waited for 1 s at most.
  // Idempotent.
  void Stop();

 private:
  struct Impl;
  explicit MetricsEndpoint(std::unique_ptr<Impl> impl, std::string address);

  std::unique_ptr<Impl> impl_;
  const std::string address_;
};

}  // namespace embert::rpc

#endif  // EMBERT_RPC_METRICS_ENDPOINT_H_
