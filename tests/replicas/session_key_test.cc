// The session key against the real embertd: x-embert-session must equal the
// request's session_id where both are present; CreateSession takes the id the
// client proposes, answers a retry of itself with the first answer, and keeps
// both across a kill -9 with a state_dir. About 2 s.
#include <signal.h>

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "absl/strings/str_cat.h"
#include "embert/client/channel.h"
#include "embert/client/random_panorama.h"
#include "embert/v1/agent.grpc.pb.h"
#include "server/embertd_process.h"

namespace embert::replicas {
namespace {

using server::testing::EmbertdProcess;

constexpr char kId[] = "0123456789abcdef0123456789abcdef";

class SessionKeyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto model = server::testing::RandomModelDir("tiny");
    ASSERT_TRUE(model.ok()) << model.status();
    model_ = *model;
    state_ = server::testing::FreshDir("session_key_state");
    Start();
  }

  void Start() {
    auto p = EmbertdProcess::Start(
        {"--model", model_, "--listen", "127.0.0.1:0", "--threads", "1", "--state-dir", state_});
    ASSERT_TRUE(p.ok()) << p.status();
    process_ = std::make_unique<EmbertdProcess>(*std::move(p));
    auto channel = client::MakeChannel(process_->addresses().at(0));
    ASSERT_TRUE(channel.ok()) << channel.status();
    stub_ = v1::Agent::NewStub(*channel);
  }

  // a call with `header` as x-embert-session ("": none)
  template <typename Request, typename Response, typename Method>
  grpc::Status Call(Method method, const Request& request, Response* response, const std::string& header) {
    grpc::ClientContext ctx;
    ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(10)));
    client::SetSessionKey(&ctx, header);
    return (stub_.get()->*method)(&ctx, request, response);
  }

  grpc::Status Create(const v1::CreateSessionRequest& r, v1::CreateSessionResponse* out,
                      const std::string& header) {
    return Call(&v1::Agent::Stub::CreateSession, r, out, header);
  }

  static v1::CreateSessionRequest Request(const std::string& id) {
    v1::CreateSessionRequest r;
    r.set_session_id(id);
    r.set_goal("Put a washed apple in the fridge.");
    r.add_instructions("Walk to the sink.");
    return r;
  }

  v1::ServerStats Stats() {
    v1::ServerStats stats;
    EXPECT_TRUE(Call(&v1::Agent::Stub::GetStats, v1::GetStatsRequest(), &stats, "").ok());
    return stats;
  }

  std::string model_, state_;
  std::unique_ptr<EmbertdProcess> process_;
  std::unique_ptr<v1::Agent::Stub> stub_;
};

TEST_F(SessionKeyTest, HeaderMustEqualTheRequestsId) {
  v1::CreateSessionResponse created;
  ASSERT_TRUE(Create(Request(kId), &created, kId).ok());
  EXPECT_EQ(created.session_id(), kId);  // the proposal taken
  v1::GetSessionRequest get;
  get.set_session_id(kId);
  v1::SessionInfo info;
  EXPECT_TRUE(Call(&v1::Agent::Stub::GetSession, get, &info, kId).ok());
  EXPECT_TRUE(Call(&v1::Agent::Stub::GetSession, get, &info, "").ok());  // the header is optional
  const std::string other = "ffffffffffffffffffffffffffffffff";
  grpc::Status s = Call(&v1::Agent::Stub::GetSession, get, &info, other);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message(), absl::StrCat("x-embert-session = \"", other, "\" but session_id = \"", kId,
                                            "\"; they must be equal (docs/api.md, \"Session key\")"));
  // a Step and a CloseSession are held to it as well, before anything else
  v1::StepRequest step;
  step.set_session_id(kId);
  v1::StepResponse stepped;
  s = Call(&v1::Agent::Stub::Step, step, &stepped, other);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("x-embert-session"), std::string::npos) << s.error_message();
  v1::CloseSessionRequest close;
  close.set_session_id(kId);
  v1::CloseSessionResponse closed;
  EXPECT_EQ(Call(&v1::Agent::Stub::CloseSession, close, &closed, other).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  // a creation without a body id but with a header names both
  v1::CreateSessionResponse again;
  s = Create(Request(""), &again, other);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("but session_id = \"\""), std::string::npos) << s.error_message();
  // twice is refused; calls about no session ignore it
  {
    grpc::ClientContext ctx;
    ctx.AddMetadata(client::kSessionKeyMetadata, kId);
    ctx.AddMetadata(client::kSessionKeyMetadata, kId);
    s = stub_->GetSession(&ctx, get, &info);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(s.error_message().find("appears 2 times"), std::string::npos) << s.error_message();
  }
  v1::ModelInfo model;
  EXPECT_TRUE(Call(&v1::Agent::Stub::GetModelInfo, v1::GetModelInfoRequest(), &model, other).ok());
  EXPECT_TRUE(Call(&v1::Agent::Stub::CloseSession, close, &closed, kId).ok());
  EXPECT_EQ(Stats().sessions_active(), 0u);
}

TEST_F(SessionKeyTest, ProposedIdsAreCheckedAndARetryGetsTheFirstAnswer) {
  v1::CreateSessionResponse first, retried;
  ASSERT_TRUE(Create(Request(kId), &first, kId).ok());
  ASSERT_TRUE(Create(Request(kId), &retried, kId).ok());
  EXPECT_EQ(retried.SerializeAsString(), first.SerializeAsString());
  EXPECT_EQ(Stats().sessions_created(), 1u);
  EXPECT_EQ(Stats().sessions_active(), 1u);
  // another request under the same id is not a retry
  v1::CreateSessionRequest other = Request(kId);
  other.set_goal("Slice the bread.");
  grpc::Status s = Create(other, &retried, kId);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_NE(s.error_message().find(absl::StrCat("session_id = \"", kId, "\" is already open")),
            std::string::npos)
      << s.error_message();
  // a malformed proposal, with the header or without
  for (const std::string& bad : {std::string("ABCDEF0123456789ABCDEF0123456789"), std::string("abc")}) {
    s = Create(Request(bad), &retried, bad);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad;
    EXPECT_EQ(s.error_message(), absl::StrCat("session_id = \"", bad, "\" is not 32 lower-case hex digits"));
  }
  // no proposal: the server draws one
  v1::CreateSessionResponse drawn;
  ASSERT_TRUE(Create(Request(""), &drawn, "").ok());
  EXPECT_EQ(drawn.session_id().size(), 32u);
  EXPECT_NE(drawn.session_id(), kId);
}

TEST_F(SessionKeyTest, ARetryAfterARestartStillGetsTheFirstAnswerUntilTheFirstStep) {
  v1::CreateSessionResponse first, retried;
  ASSERT_TRUE(Create(Request(kId), &first, kId).ok());
  ASSERT_EQ(process_->Stop(SIGKILL), 128 + SIGKILL);
  Start();
  ASSERT_TRUE(Create(Request(kId), &retried, kId).ok());
  EXPECT_EQ(retried.session_id(), kId);
  EXPECT_EQ(retried.instructions_size(), first.instructions_size());
  EXPECT_EQ(Stats().sessions_restored(), 1u);
  // after a step the session has moved on: the same request is no retry any more
  v1::ModelInfo info;
  ASSERT_TRUE(Call(&v1::Agent::Stub::GetModelInfo, v1::GetModelInfoRequest(), &info, "").ok());
  std::mt19937_64 rng(1);
  v1::StepRequest step;
  step.set_session_id(kId);
  *step.mutable_panorama() = client::RandomPanorama(client::ShapeFromModelInfo(info), rng);
  v1::StepResponse stepped;
  ASSERT_TRUE(Call(&v1::Agent::Stub::Step, step, &stepped, kId).ok());
  EXPECT_EQ(Create(Request(kId), &retried, kId).error_code(), grpc::StatusCode::ALREADY_EXISTS);
}

}  // namespace
}  // namespace embert::replicas
