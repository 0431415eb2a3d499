// `embert bench server`'s load modes (duration, open loop, concurrency limit,
// errors by code, RSS samples) against the real embertd with a small
// max_sessions: overload is counted as RESOURCE_EXHAUSTED and the server keeps
// serving.
#include <signal.h>

#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/string_view.h"
#include "embert/client/bench_server.h"
#include "embert/client/channel.h"
#include "embert/client/command.h"
#include "embert/client/random_panorama.h"
#include "embert/v1/agent.grpc.pb.h"
#include "embertd_process.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace embert::server {
namespace {

using testing::EmbertdProcess;

// embertd with the tiny random model on a Unix socket, at most `max_sessions` open
EmbertdProcess StartServer(int max_sessions) {
  absl::StatusOr<std::string> dir = testing::RandomModelDir("tiny", 3);
  EXPECT_TRUE(dir.ok()) << dir.status();
  if (!dir.ok()) std::abort();
  std::string sock = testing::FreshDir("bench_sock") + "/embertd.sock";
  absl::StatusOr<EmbertdProcess> p =
      EmbertdProcess::Start({"--model-dir", *dir, "--threads", "1", "--listen", "unix:" + sock, "--log-level",
                             "warn", "--max-sessions", std::to_string(max_sessions)});
  EXPECT_TRUE(p.ok()) << p.status();
  if (!p.ok()) std::abort();
  return std::move(*p);
}

// the server is alive, healthy, and opens and steps a new session
void ExpectStillServes(const EmbertdProcess& server) {
  ASSERT_EQ(::kill(server.pid(), 0), 0) << "embertd is gone: " << server.Log();
  auto channel = client::MakeChannel(server.addresses()[0]);
  ASSERT_TRUE(channel.ok()) << channel.status();
  auto health = grpc::health::v1::Health::NewStub(*channel);
  grpc::health::v1::HealthCheckResponse h;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(health->Check(&ctx, {}, &h).ok());
  }
  EXPECT_EQ(h.status(), grpc::health::v1::HealthCheckResponse::SERVING);

  auto agent = v1::Agent::NewStub(*channel);
  v1::ModelInfo info;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(agent->GetModelInfo(&ctx, {}, &info).ok());
  }
  v1::CreateSessionRequest create;
  create.set_goal("Put a clean apple in the fridge.");
  create.add_instructions("Walk to the sink.");
  v1::CreateSessionResponse session;
  {
    grpc::ClientContext ctx;
    grpc::Status s = agent->CreateSession(&ctx, create, &session);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  std::mt19937_64 rng(7);
  v1::StepRequest step;
  step.set_session_id(session.session_id());
  *step.mutable_panorama() = client::RandomPanorama(client::ShapeFromModelInfo(info), rng);
  v1::StepResponse response;
  grpc::ClientContext ctx;
  grpc::Status s = agent->Step(&ctx, step, &response);
  EXPECT_TRUE(s.ok()) << s.error_message();
}

TEST(BenchServerLoad, OpenLoopOverloadCountsResourceExhausted) {
  EmbertdProcess server = StartServer(2);
  client::BenchServerOptions o;
  o.server = server.addresses()[0];
  o.sessions = 5;  // 3 more than max_sessions
  o.rate = 40;
  o.duration_s = 1.5;
  o.concurrency = 2;
  o.rss_pid = server.pid();
  absl::StatusOr<client::BenchServerResult> r = client::RunServerBench(o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->refused_sessions, 3);
  EXPECT_EQ(r->errors_by_code, (std::map<std::string, int>{{"RESOURCE_EXHAUSTED", 3}})) << r->first_error;
  EXPECT_EQ(r->errors, 3);
  // the schedule has rate x duration slots and the open sessions take all of them
  EXPECT_EQ(r->issued, 60);
  EXPECT_EQ(r->steps, 60);
  EXPECT_GT(r->achieved_rate, 0);
  EXPECT_LE(r->late, r->issued);
  std::vector<std::string> at;
  for (const client::RssSample& s : r->rss) {
    at.push_back(s.at);
    EXPECT_GT(s.rss_kb, 0u) << s.at;
  }
  EXPECT_EQ(at, (std::vector<std::string>{"cold", "start", "q1", "q2", "q3", "q4", "closed"}));

  std::string json = client::BenchServerResultToJson(*r);
  for (const char* key : {"\"errors_by_code\"", "\"RESOURCE_EXHAUSTED\": 3", "\"issued\"",
                          "\"achieved_rate\"", "\"late\"", "\"rss_kb\"", "\"closed\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  ExpectStillServes(server);
}

TEST(BenchServerLoad, ClosedLoopTakesTurnsUnderConcurrencyLimit) {
  EmbertdProcess server = StartServer(3);
  client::BenchServerOptions o;
  o.server = server.addresses()[0];
  o.sessions = 5;
  o.steps = 4;
  o.concurrency = 1;
  absl::StatusOr<client::BenchServerResult> r = client::RunServerBench(o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->refused_sessions, 2);
  EXPECT_EQ(r->errors_by_code, (std::map<std::string, int>{{"RESOURCE_EXHAUSTED", 2}}));
  EXPECT_EQ(r->steps, 12);  // every open session got all its steps
  EXPECT_EQ(r->issued, 0);  // closed loop
  EXPECT_TRUE(r->rss.empty());

  // the refused sessions did not stay counted against the limit
  o.sessions = 3;
  o.duration_s = 0.5;
  r = client::RunServerBench(o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->errors, 0) << r->first_error;
  EXPECT_GT(r->steps, 0);
  ExpectStillServes(server);
}

TEST(BenchServerLoad, RefusesBadOptionsNamingTheFlag) {
  client::BenchServerOptions o;
  o.duration_s = -1;
  absl::Status s = o.Validate();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("--duration"), absl::string_view::npos) << s;
  o.duration_s = 0;
  o.concurrency = -2;
  EXPECT_NE(o.Validate().message().find("--concurrency"), absl::string_view::npos);
  o.concurrency = 0;
  o.rss_pid = 0x3fffffff;  // above pid_max
  o.server = "unix:/nonexistent/embertd.sock";
  absl::StatusOr<client::BenchServerResult> r = client::RunServerBench(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("--rss-pid"), absl::string_view::npos) << r.status();
}

TEST(BenchServerLoad, DurationExcludesSteps) {
  CLI::App app;
  client::CommandRun run;
  client::AddBenchCommand(app, &run);
  std::vector<std::string> args = {"1", "--duration", "3", "--steps", "server", "bench"};
  try {
    app.parse(args);  // CLI11 takes the arguments reversed
    FAIL() << "--steps with --duration was accepted";
  } catch (const CLI::ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("--duration"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--steps"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace embert::server
