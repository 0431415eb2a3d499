// The /metrics HTTP endpoint over a real TCP socket: what it answers, the
// addresses it takes and the ports it refuses.
#include "embert/rpc/metrics_endpoint.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "httplib.h"

namespace embert::rpc {
namespace {

using ::testing::HasSubstr;

int PortOf(const std::string& address) { return std::stoi(address.substr(address.rfind(':') + 1)); }

TEST(ParseHostPort, TakesHostPortAndBracketedIpv6) {
  auto a = ParseHostPort("metrics_listen", "127.0.0.1:9464");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->host, "127.0.0.1");
  EXPECT_EQ(a->port, 9464);
  auto b = ParseHostPort("metrics_listen", "[::1]:0");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->host, "::1");
  EXPECT_EQ(b->port, 0);
  auto c = ParseHostPort("metrics_listen", "localhost:65535");
  ASSERT_TRUE(c.ok()) << c.status();
}

TEST(ParseHostPort, RefusesWithTheKeyAndValue) {
  for (const char* bad :
       {"9464", ":9464", "host:", "host:65536", "host:-1", "host:12a", "::1:9464", "unix:/x"}) {
    auto r = ParseHostPort("metrics_listen", bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(r.status().message(), HasSubstr(std::string("metrics_listen = \"") + bad + "\"")) << bad;
  }
}

TEST(MetricsEndpoint, ServesTheTextFormatOnAnEphemeralPort) {
  MetricRegistry m;
  Counter& c = m.AddCounter("t_scrapes_total", "Counted by the test.");
  c.Increment(4);
  auto endpoint = MetricsEndpoint::Start("127.0.0.1:0", m);
  ASSERT_TRUE(endpoint.ok()) << endpoint.status();
  const std::string& address = (*endpoint)->address();
  ASSERT_THAT(address, ::testing::StartsWith("127.0.0.1:"));
  const int port = PortOf(address);
  ASSERT_GT(port, 0);

  httplib::Client client("127.0.0.1", port);
  auto res = client.Get("/metrics");
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "text/plain; version=0.0.4");
  EXPECT_EQ(res->body, m.TextFormat());
  EXPECT_THAT(res->body, HasSubstr("\nt_scrapes_total 4\n"));
  c.Increment();  // each scrape reads the values anew
  res = client.Get("/metrics");
  ASSERT_TRUE(res);
  EXPECT_THAT(res->body, HasSubstr("\nt_scrapes_total 5\n"));

  res = client.Get("/");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);

  (*endpoint)->Stop();
  (*endpoint)->Stop();  // idempotent
  httplib::Client after("127.0.0.1", port);
  after.set_connection_timeout(1);
  EXPECT_FALSE(after.Get("/metrics"));
}

TEST(MetricsEndpoint, AnIdleConnectionHoldsStopForASecondAtMost) {
  MetricRegistry m;
  auto endpoint = MetricsEndpoint::Start("127.0.0.1:0", m);
  ASSERT_TRUE(endpoint.ok()) << endpoint.status();
  // a client that connects and sends nothing keeps a serving thread waiting for its request
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(PortOf((*endpoint)->address())));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)), 0);
  absl::SleepFor(absl::Milliseconds(100));
  const absl::Time t0 = absl::Now();
  (*endpoint)->Stop();
  EXPECT_LT(absl::Now() - t0, absl::Milliseconds(2500));
  close(fd);
}

TEST(MetricsEndpoint, RefusesAPortInUse) {
  MetricRegistry m;
  auto first = MetricsEndpoint::Start("127.0.0.1:0", m);
  ASSERT_TRUE(first.ok()) << first.status();
  auto second = MetricsEndpoint::Start((*first)->address(), m);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(second.status().message(), HasSubstr("'" + (*first)->address() + "'"));
  EXPECT_THAT(second.status().message(), HasSubstr("in use"));
}

TEST(MetricsEndpoint, RefusesAnAddressThatIsNotHostPort) {
  MetricRegistry m;
  auto r = MetricsEndpoint::Start("nonsense", m);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("metrics_listen = \"nonsense\""));
}

TEST(MetricsEndpoint, RefusesAHostThatIsNotLocal) {
  MetricRegistry m;
  // TEST-NET-1 (RFC 5737): never an address of this machine
  auto r = MetricsEndpoint::Start("192.0.2.1:0", m);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(r.status().message(), HasSubstr("'192.0.2.1:0'"));
}

}  // namespace
}  // namespace embert::rpc
