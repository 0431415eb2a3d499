// The server runner both daemons use (rpc/daemon_server.h), on a real Unix
// socket and a real metrics port: health, the ticks, the order of the
// shutdown steps, the tokens, the ready file and the signal loop.
#include "embert/rpc/daemon_server.h"

#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "embert/v1/agent.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace embert::rpc {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

class DaemonServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / absl::StrCat("embert_daemon_server_", getpid());
    std::filesystem::create_directories(dir_);
    settings_.listen = {"unix:" + (dir_ / "d.sock").string()};
    settings_.metrics_listen = "127.0.0.1:0";
    metrics_.AddGaugeFunction("t_open", "Open things.", [] { return 3; });
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  void Log(const std::string& what) {
    absl::MutexLock l(&mu_);
    log_.push_back(what);
  }
  std::vector<std::string> Logged() {
    absl::MutexLock l(&mu_);
    return log_;
  }
  grpc::Status Health() {
    auto stub = grpc::health::v1::Health::NewStub(
        grpc::CreateChannel(settings_.listen[0], grpc::InsecureChannelCredentials()));
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
    grpc::health::v1::HealthCheckResponse response;
    grpc::Status s = stub->Check(&context, grpc::health::v1::HealthCheckRequest(), &response);
    if (s.ok() && response.status() != grpc::health::v1::HealthCheckResponse::SERVING) {
      return grpc::Status(grpc::StatusCode::UNKNOWN, "not SERVING");
    }
    return s;
  }

  std::filesystem::path dir_;
  ServeSettings settings_;
  MetricRegistry metrics_;
  v1::Agent::CallbackService service_;  // every method UNIMPLEMENTED: the runner is the subject
  CallGate calls_{"test"};
  absl::Mutex mu_;
  std::vector<std::string> log_ ABSL_GUARDED_BY(mu_);
};

TEST_F(DaemonServerTest, ServesHealthAndMetricsTicksAndShutsDownInOrder) {
  std::atomic<int> ticks{0};
  DaemonServer daemon({[this] { Log("drained"); }, [this] { Log("stopped"); }});
  ASSERT_TRUE(daemon.LoadTokens("").ok());
  bool configured = false;
  ASSERT_TRUE(
      daemon
          .Serve(settings_, {&service_, &calls_, &metrics_, [&](grpc::ServerBuilder&) { configured = true; }})
          .ok());
  EXPECT_TRUE(configured);
  daemon.Every(absl::Milliseconds(10), [&] {
    if (++ticks == 1) Log("tick");
  });
  ASSERT_THAT(daemon.addresses(), ElementsAre(settings_.listen[0]));
  EXPECT_TRUE(Health().ok());
  struct stat st;
  ASSERT_EQ(stat((dir_ / "d.sock").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660u);

  const std::string address = daemon.metrics_address();
  const int port = std::stoi(address.substr(address.rfind(':') + 1));
  ASSERT_GT(port, 0) << address;
  httplib::Client http("127.0.0.1", port);
  auto res = http.Get("/metrics");
  ASSERT_TRUE(res);
  EXPECT_THAT(res->body, HasSubstr("\nt_open 3\n"));

  EXPECT_EQ(daemon.ReloadTokens().code(), absl::StatusCode::kFailedPrecondition);
  for (int i = 0; i < 200 && ticks == 0; ++i) absl::SleepFor(absl::Milliseconds(10));
  EXPECT_EQ(daemon.Shutdown(absl::Seconds(2)), 0);
  // the ticks stopped between the two steps: none runs after "stopped"
  const int after = ticks;
  absl::SleepFor(absl::Milliseconds(50));
  EXPECT_EQ(ticks, after);
  EXPECT_THAT(Logged(), ElementsAre("tick", "drained", "stopped"));
  EXPECT_FALSE(Health().ok());
  EXPECT_FALSE(httplib::Client("127.0.0.1", port).Get("/metrics"));
  EXPECT_EQ(daemon.Shutdown(absl::Seconds(2)), 0);  // idempotent: the steps ran once
  EXPECT_EQ(Logged().size(), 3u);
}

TEST_F(DaemonServerTest, TokensAreLoadedAndReloaded) {
  DaemonServer daemon;
  EXPECT_FALSE(daemon.LoadTokens((dir_ / "missing").string()).ok());
  const std::string tokens = (dir_ / "tokens").string();
  std::ofstream(tokens) << "alice " << std::string(64, 'a') << "\n";
  ASSERT_TRUE(daemon.LoadTokens(tokens).ok());
  ASSERT_TRUE(daemon.Serve(settings_, {&service_, &calls_, &metrics_, {}}).ok());
  std::ofstream(tokens) << "alice " << std::string(64, 'a') << "\nbob " << std::string(64, 'b') << "\n";
  int tenants = 0;
  ASSERT_TRUE(daemon.ReloadTokens(&tenants).ok());
  EXPECT_EQ(tenants, 2);
}

TEST_F(DaemonServerTest, AListenerThatCannotBindIsTheError) {
  DaemonServer first;
  ASSERT_TRUE(first.Serve(settings_, {&service_, &calls_, &metrics_, {}}).ok());
  DaemonServer second({[this] { Log("drained"); }, {}});
  CallGate other("other");
  ServeSettings same = settings_;
  same.metrics_listen.clear();
  absl::Status s = second.Serve(same, {&service_, &other, &metrics_, {}});
  EXPECT_EQ(s.code(), absl::StatusCode::kUnavailable) << s;
  EXPECT_THAT(s.message(), HasSubstr(settings_.listen[0].substr(5)));
  EXPECT_TRUE(Health().ok());  // the first keeps serving
  EXPECT_EQ(second.Shutdown(absl::Seconds(1)), 0);
  EXPECT_THAT(Logged(), ElementsAre("drained"));
}

TEST_F(DaemonServerTest, ReadyFileIsWrittenWholeOrNamesThePath) {
  const std::string ready = (dir_ / "ready").string();
  ASSERT_TRUE(WriteReadyFile(ready, {"unix:/a.sock", "127.0.0.1:5"}).ok());
  std::stringstream text;
  text << std::ifstream(ready).rdbuf();
  EXPECT_EQ(text.str(), "unix:/a.sock\n127.0.0.1:5\n");
  EXPECT_FALSE(std::filesystem::exists(ready + ".tmp"));
  absl::Status s = WriteReadyFile((dir_ / "no" / "ready").string(), {"x"});
  EXPECT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr((dir_ / "no" / "ready").string()));
}

// SIGHUP reloads and keeps serving; SIGTERM shuts down with every call answered.
TEST_F(DaemonServerTest, SignalsReloadThenShutDown) {
  const sigset_t signals = BlockDaemonSignals();
  DaemonServer daemon({[this] { Log("drained"); }, {}});
  ASSERT_TRUE(daemon.Serve(settings_, {&service_, &calls_, &metrics_, {}}).ok());
  const pthread_t self = pthread_self();
  std::thread sender([&] {
    pthread_kill(self, SIGHUP);
    absl::SleepFor(absl::Milliseconds(100));
    if (Health().ok()) Log("serving after SIGHUP");
    pthread_kill(self, SIGTERM);
  });
  EXPECT_EQ(ServeUntilSignalled(signals, daemon, 1), kExitOk);
  sender.join();
  pthread_sigmask(SIG_UNBLOCK, &signals, nullptr);
  EXPECT_THAT(Logged(), ElementsAre("serving after SIGHUP", "drained"));
}

}  // namespace
}  // namespace embert::rpc
