// Three embertd replicas on loopback TCP, each with its own state_dir, behind
// the real HAProxy running deploy/haproxy.cfg: 30 sessions stepped through the
// balancer each live on exactly one replica, which ran all of their steps; a
// replica killed with SIGKILL and started again on its port and state_dir
// takes its sessions back, which carry on through the client's retries, while
// the sessions of the other replicas never retry a call. About 10 s.
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "embert/client/channel.h"
#include "embert/client/random_panorama.h"
#include "embert/v1/agent.grpc.pb.h"
#include "server/embertd_process.h"

namespace embert::replicas {
namespace {

using server::testing::EmbertdProcess;

constexpr int kReplicas = 3;
constexpr int kSessions = 30;

// a loopback TCP port nothing listens on now
int FreePort() {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// `haproxy -db -f deploy/haproxy.cfg` with the addresses in its environment, killed at the end
class Haproxy {
 public:
  Haproxy(const std::map<std::string, std::string>& env, const std::string& log) : log_(log) {
    std::vector<std::string> vars;
    for (char** e = environ; *e != nullptr; ++e) vars.emplace_back(*e);
    for (const auto& [k, v] : env) vars.push_back(k + "=" + v);
    std::vector<std::string> args = {"haproxy", "-db", "-f", EMBERT_SOURCE_DIR "/deploy/haproxy.cfg"};
    std::vector<char*> argv, envp;
    for (std::string& a : args) argv.push_back(a.data());
    for (std::string& v : vars) envp.push_back(v.data());
    argv.push_back(nullptr);
    envp.push_back(nullptr);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      dup2(fd, 1);
      dup2(fd, 2);
      execvpe(argv[0], argv.data(), envp.data());
      _exit(127);
    }
    close(fd);
  }
  ~Haproxy() {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  std::string Log() const { return ReadAll(log_); }
  // waits until the log holds `count` lines with `text`
  bool WaitForLog(const std::string& text, int count, absl::Duration timeout) const {
    for (absl::Time end = absl::Now() + timeout; absl::Now() < end; absl::SleepFor(absl::Milliseconds(50))) {
      const std::string log = Log();
      int n = 0;
      for (size_t at = log.find(text); at != std::string::npos; at = log.find(text, at + 1)) ++n;
      if (n >= count) return true;
    }
    return false;
  }

 private:
  pid_t pid_ = -1;
  std::string log_;
};

// one session driven through the balancer as embert's episode runner drives it
struct Session {
  std::string id;
  int steps = 0;
  int retries = 0;
  absl::Duration slowest;  // the longest Step call, its retries included
  v1::Action last_action = v1::ACTION_UNSPECIFIED;
  std::string error;
};

client::RetryPolicy Policy() {
  client::RetryPolicy p;
  p.initial_backoff = absl::Milliseconds(50);
  p.max_backoff = absl::Milliseconds(500);
  p.budget = absl::Seconds(30);
  return p;
}

void CreateSession(v1::Agent::Stub* stub, Session* s) {
  v1::CreateSessionRequest r;
  r.set_goal("Put a washed apple in the fridge.");
  r.add_instructions("Walk to the sink.");
  r.add_instructions("Wash the apple.");
  v1::CreateSessionResponse out;
  grpc::Status st = client::CallWithRetries(
      Policy(), absl::Seconds(10),
      [&](grpc::ClientContext* ctx) {
        client::ProposeSessionId(ctx, r.mutable_session_id());
        return stub->CreateSession(ctx, r, &out);
      },
      &s->retries);
  if (!st.ok()) s->error = absl::StrCat("CreateSession: ", st.error_message());
  s->id = out.session_id();
  if (st.ok() && s->id != r.session_id()) s->error = "the server did not take the proposed id";
}

// `count` more steps, each with its index and the session's key, `pause` apart
void StepSession(v1::Agent::Stub* stub, const client::PanoramaShape& shape, int count, absl::Duration pause,
                 Session* s) {
  std::mt19937_64 rng(std::hash<std::string>()(s->id) + static_cast<uint64_t>(s->steps));
  for (int k = 0; k < count && s->error.empty(); ++k) {
    v1::StepRequest req;
    req.set_session_id(s->id);
    *req.mutable_panorama() = client::RandomPanorama(shape, rng);
    req.set_step(static_cast<uint32_t>(s->steps));
    if (s->steps > 0) {
      req.mutable_last_action_result()->set_action(s->last_action);
      req.mutable_last_action_result()->set_success(true);
    }
    v1::StepResponse out;
    const absl::Time t0 = absl::Now();
    grpc::Status st = client::CallWithRetries(
        Policy(), absl::Seconds(10), [&](grpc::ClientContext* ctx) { return stub->Step(ctx, req, &out); },
        &s->retries, s->id);
    s->slowest = std::max(s->slowest, absl::Now() - t0);
    if (!st.ok()) {
      s->error = absl::StrCat("Step ", s->steps, ": ", st.error_message());
      return;
    }
    ++s->steps;
    s->last_action = out.action();
    absl::SleepFor(pause);
  }
}

class ReplicasTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto model = server::testing::RandomModelDir("tiny");
    ASSERT_TRUE(model.ok()) << model.status();
    model_ = *model;
    dir_ = server::testing::FreshDir("replicas");
    ASSERT_EQ(std::system("command -v haproxy > /dev/null"), 0)
        << "haproxy is not installed (scripts/setup installs it)";
    std::map<std::string, std::string> env = {{"EMBERT_LB_AGENT", absl::StrCat("127.0.0.1:", FreePort())},
                                              {"EMBERT_LB_SIM", absl::StrCat("127.0.0.1:", FreePort())}};
    for (int i = 0; i < kReplicas; ++i) {
      addresses_.push_back(absl::StrCat("127.0.0.1:", FreePort()));
      env[absl::StrCat("EMBERTD_", i)] = addresses_.back();
      env[absl::StrCat("EMBERT_SIM_", i)] =
          absl::StrCat("127.0.0.1:", FreePort());  // none: this test is embertd's
    }
    balancer_address_ = env["EMBERT_LB_AGENT"];
    // the balancer first: its gRPC health check finds each replica down, then, once the
    // replica serves, SERVING
    haproxy_ = std::make_unique<Haproxy>(env, dir_ + "/haproxy.log");
    for (int i = 0; i < kReplicas; ++i) {
      ASSERT_TRUE(
          haproxy_->WaitForLog(absl::StrCat("embertd_any/embertd-", i, " is DOWN"), 1, absl::Seconds(15)))
          << haproxy_->Log();
    }
    for (int i = 0; i < kReplicas; ++i) StartReplica(i);
    for (int i = 0; i < kReplicas; ++i) {
      ASSERT_TRUE(
          haproxy_->WaitForLog(absl::StrCat("embertd_any/embertd-", i, " is UP, reason: Layer7 check passed"),
                               1, absl::Seconds(15)))
          << haproxy_->Log();
    }
    for (const std::string& a : addresses_) {
      auto channel = client::MakeChannel(a, {.own_connection = true});
      ASSERT_TRUE(channel.ok()) << channel.status();
      direct_.push_back(v1::Agent::NewStub(*channel));
    }
    auto channel = client::MakeChannel(balancer_address_);
    ASSERT_TRUE(channel.ok()) << channel.status();
    ASSERT_TRUE(client::WaitConnected(*channel, balancer_address_, absl::Seconds(10)).ok());
    balancer_ = v1::Agent::NewStub(*channel);
  }

  void StartReplica(int i) {
    auto p = EmbertdProcess::Start({"--model", model_, "--listen", addresses_[static_cast<size_t>(i)],
                                    "--threads", "1", "--state-dir", absl::StrCat(dir_, "/state-", i)});
    ASSERT_TRUE(p.ok()) << p.status();
    if (static_cast<int>(replicas_.size()) <= i) replicas_.resize(static_cast<size_t>(i) + 1);
    replicas_[static_cast<size_t>(i)] = std::make_unique<EmbertdProcess>(*std::move(p));
  }

  // the replica that holds session `s`, asked of each replica directly; -1 unless exactly
  // one holds it, with all of its steps
  int Holder(const Session& s) {
    int holder = -1, holders = 0;
    for (int i = 0; i < kReplicas; ++i) {
      grpc::ClientContext ctx;
      ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(10)));
      v1::GetSessionRequest r;
      r.set_session_id(s.id);
      v1::SessionInfo info;
      grpc::Status st = direct_[static_cast<size_t>(i)]->GetSession(&ctx, r, &info);
      if (st.ok()) {
        ++holders;
        holder = static_cast<int>(info.steps()) == s.steps ? i : -2;
      } else {
        EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND) << st.error_message();
      }
    }
    return holders == 1 ? holder : -1;
  }

  v1::ServerStats Stats(v1::Agent::Stub* stub) {
    grpc::ClientContext ctx;
    ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(10)));
    v1::ServerStats stats;
    grpc::Status st = stub->GetStats(&ctx, v1::GetStatsRequest(), &stats);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return stats;
  }

  std::string model_, dir_, balancer_address_;
  std::vector<std::string> addresses_;
  std::unique_ptr<Haproxy> haproxy_;
  std::vector<std::unique_ptr<EmbertdProcess>> replicas_;
  std::vector<std::unique_ptr<v1::Agent::Stub>> direct_;
  std::unique_ptr<v1::Agent::Stub> balancer_;
};

TEST_F(ReplicasTest, SessionsStayOnTheirReplicaAndSurviveItsLoss) {
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(balancer_->GetModelInfo(&ctx, v1::GetModelInfoRequest(), &info).ok());
  const client::PanoramaShape shape = client::ShapeFromModelInfo(info);
  std::vector<Session> sessions(kSessions);
  {
    std::vector<std::thread> threads;
    for (Session& s : sessions) {
      threads.emplace_back([&, s = &s] {
        CreateSession(balancer_.get(), s);
        StepSession(balancer_.get(), shape, 4, absl::ZeroDuration(), s);
      });
    }
    for (std::thread& t : threads) t.join();
  }
  std::vector<int> holder(kSessions), held(kReplicas, 0);
  for (int k = 0; k < kSessions; ++k) {
    ASSERT_EQ(sessions[static_cast<size_t>(k)].error, "") << k;
    holder[static_cast<size_t>(k)] = Holder(sessions[static_cast<size_t>(k)]);
    ASSERT_GE(holder[static_cast<size_t>(k)], 0) << "session " << k << " is not on exactly one replica";
    ++held[static_cast<size_t>(holder[static_cast<size_t>(k)])];
  }
  for (int i = 0; i < kReplicas; ++i) {
    const v1::ServerStats stats = Stats(direct_[static_cast<size_t>(i)].get());
    EXPECT_GT(held[static_cast<size_t>(i)], 0) << "replica " << i << " got no session";
    EXPECT_EQ(stats.sessions_active(), static_cast<uint64_t>(held[static_cast<size_t>(i)])) << i;
    EXPECT_EQ(stats.steps(), 4u * held[static_cast<size_t>(i)]) << "replica " << i << " ran another's step";
  }

  // the replica with the most sessions dies while every session steps, and comes back
  const int victim = static_cast<int>(std::max_element(held.begin(), held.end()) - held.begin());
  std::vector<std::thread> threads;
  for (Session& s : sessions) {
    s.retries = 0;
    threads.emplace_back(
        [&, s = &s] { StepSession(balancer_.get(), shape, 12, absl::Milliseconds(100), s); });
  }
  absl::SleepFor(absl::Milliseconds(400));
  const absl::Time killed = absl::Now();
  ASSERT_EQ(replicas_[static_cast<size_t>(victim)]->Stop(SIGKILL), 128 + SIGKILL);
  // meanwhile calls about no session find a live replica
  for (int k = 0; k < 6; ++k) Stats(balancer_.get());
  absl::SleepFor(absl::Milliseconds(800));
  StartReplica(victim);
  const absl::Duration down = absl::Now() - killed;
  for (std::thread& t : threads) t.join();

  int victim_retries = 0;
  absl::Duration victim_wait, others_wait;
  for (int k = 0; k < kSessions; ++k) {
    const Session& s = sessions[static_cast<size_t>(k)];
    EXPECT_EQ(s.error, "") << "session " << k << " on replica " << holder[static_cast<size_t>(k)];
    EXPECT_EQ(s.steps, 16) << k;
    EXPECT_EQ(Holder(s), holder[static_cast<size_t>(k)]) << "session " << k << " moved";
    if (holder[static_cast<size_t>(k)] == victim) {
      victim_retries += s.retries;
      victim_wait = std::max(victim_wait, s.slowest);
    } else {
      others_wait = std::max(others_wait, s.slowest);
      EXPECT_EQ(s.retries, 0) << "session " << k << " of live replica " << holder[static_cast<size_t>(k)]
                              << " saw an error";
    }
  }
  // the balancer's retries (conn-failure, empty-response) or the client's rode through the outage
  EXPECT_TRUE(victim_retries > 0 || victim_wait > absl::Milliseconds(300))
      << "the victim's sessions never met its absence";
  const v1::ServerStats restarted = Stats(direct_[static_cast<size_t>(victim)].get());
  EXPECT_EQ(restarted.sessions_restored(), static_cast<uint64_t>(held[static_cast<size_t>(victim)]));
  std::printf(
      "replica %d (%d sessions) down for %.2f s; its sessions retried %d calls, their slowest Step took %.2f "
      "s; "
      "the other sessions' slowest %.3f s\n",
      victim, held[static_cast<size_t>(victim)], absl::ToDoubleSeconds(down), victim_retries,
      absl::ToDoubleSeconds(victim_wait), absl::ToDoubleSeconds(others_wait));
}

}  // namespace
}  // namespace embert::replicas
