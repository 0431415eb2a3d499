// Integration tests: the real embertd binary on a Unix socket and on TCP
// loopback, against an in-process Model with the same random weights.
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_split.h"
#include "embert/client/bench_server.h"
#include "embert/client/channel.h"
#include "embert/client/random_panorama.h"
#include "embert/model/model.h"
#include "embert/model/safetensors.h"
#include "embert/model/tokenizer.h"
#include "embert/panorama/panorama.h"
#include "embert/policy/policy.h"
#include "embert/server/config.h"
#include "embert/server/convert.h"
#include "embert/v1/agent.grpc.pb.h"
#include "embertd_process.h"
#include "rpc/raw_call.h"

namespace embert::server {
namespace {

using testing::EmbertdProcess;

// bit-for-bit equality of two float arrays (so -inf == -inf and NaN payloads count)
template <typename A, typename B>
bool SameBits(const A& a, const B& b) {
  return static_cast<size_t>(a.size()) == static_cast<size_t>(b.size()) &&
         (a.size() == 0 || std::memcmp(&*a.begin(), &*b.begin(), sizeof(float) * a.size()) == 0);
}

bool SameBits(float a, float b) { return std::memcmp(&a, &b, sizeof(float)) == 0; }

// largest absolute difference, for failure messages
template <typename A, typename B>
float MaxDiff(const A& a, const B& b) {
  float d = 0;
  auto ia = a.begin();
  for (auto ib = b.begin(); ia != a.end() && ib != b.end(); ++ia, ++ib) {
    if (std::isfinite(*ia) && std::isfinite(*ib)) d = std::max(d, std::abs(*ia - *ib));
  }
  return d;
}

void ExpectChoice(const model::ObjectChoice& c, bool present, const v1::ObjectChoice& r, const char* what) {
  if (c.view < 0) {
    EXPECT_FALSE(present) << what;
    return;
  }
  ASSERT_TRUE(present) << what;
  EXPECT_EQ(static_cast<int>(r.view()), c.view) << what;
  EXPECT_EQ(static_cast<int>(r.detection()), c.index) << what;
  EXPECT_TRUE(SameBits(r.prob(), c.prob)) << what;
}

// the response carries what the in-process model produced, every float bit for bit
void ExpectSameOutput(const model::StepOutput& ref, const v1::StepResponse& r,
                      const model::ModelConfig& config) {
  EXPECT_EQ(static_cast<int>(r.step()), ref.step);
  EXPECT_EQ(r.action_name(), config.actions[ref.action]);
  EXPECT_EQ(r.action(), ActionFromName(config.actions[ref.action]));
  EXPECT_TRUE(SameBits(r.action_probs(), ref.action_probs))
      << "action_probs, step " << ref.step << ", max diff " << MaxDiff(r.action_probs(), ref.action_probs);
  EXPECT_TRUE(SameBits(r.action_logits(), ref.action_logits)) << "action_logits";
  EXPECT_TRUE(SameBits(r.object_logits(), ref.object_logits)) << "object_logits";
  EXPECT_TRUE(SameBits(r.receptacle_logits(), ref.receptacle_logits)) << "receptacle_logits";
  EXPECT_TRUE(SameBits(r.state(), ref.state)) << "state, max diff " << MaxDiff(r.state(), ref.state);
  EXPECT_TRUE(SameBits(r.next_instruction_logit(), ref.next_instruction_logit));
  EXPECT_TRUE(SameBits(r.next_instruction_prob(), ref.next_instruction_prob));
  ExpectChoice(ref.object, r.has_object(), r.object(), "object");
  ExpectChoice(ref.navigation_target, r.has_navigation_target(), r.navigation_target(), "nav");
  ExpectChoice(ref.receptacle, r.has_receptacle(), r.receptacle(), "receptacle");
  EXPECT_EQ(static_cast<int>(r.instruction_index()), ref.instruction_index);
  EXPECT_EQ(r.advanced(), ref.advanced);
  EXPECT_EQ(r.revisions_size(), 0);
}

// the response says what the in-process policy decided, and carries the
// network's output it decided from, every float bit for bit
void ExpectSameDecision(const policy::Decision& d, const model::StepOutput& out, const v1::StepResponse& r,
                        const model::ModelConfig& config, const std::string& what) {
  EXPECT_EQ(static_cast<int>(r.step()), d.step) << what;
  EXPECT_EQ(r.action_name(), config.actions[static_cast<size_t>(d.action)]) << what;
  EXPECT_TRUE(SameBits(r.action_probs(), out.action_probs)) << what << ": action_probs";
  EXPECT_TRUE(SameBits(r.object_logits(), out.object_logits)) << what << ": object_logits";
  EXPECT_TRUE(SameBits(r.state(), out.state)) << what << ": state";
  ExpectChoice(d.object, r.has_object(), r.object(), "object");
  ExpectChoice(out.navigation_target, r.has_navigation_target(), r.navigation_target(), "nav");
  EXPECT_EQ(static_cast<int>(r.instruction_index()), d.instruction_index) << what;
  EXPECT_EQ(r.advanced(), d.advanced()) << what;
  EXPECT_EQ(r.timing().batch_size() == 0, !d.network) << what;
  ASSERT_EQ(r.revisions_size(), static_cast<int>(d.revisions.size())) << what;
  for (int k = 0; k < r.revisions_size(); ++k) {
    const policy::Revision& e = d.revisions[static_cast<size_t>(k)];
    const v1::StepRevision& g = r.revisions(k);
    EXPECT_EQ(g.rule(), e.rule) << what;
    EXPECT_EQ(g.detail(), e.detail) << what;
    EXPECT_EQ(g.action_name(), config.actions[static_cast<size_t>(e.action)]) << what;
    ExpectChoice(e.object, g.has_object(), g.object(), "revision object");
  }
}

class EmbertdTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    absl::StatusOr<std::string> dir = testing::RandomModelDir("tiny", 3);
    ASSERT_TRUE(dir.ok()) << dir.status();
    model_dir_ = new std::string(*dir);
    auto model = model::Model::Load(*dir);
    ASSERT_TRUE(model.ok()) << model.status();
    model_ = model->release();
  }
  static void TearDownTestSuite() {
    delete model_;
    delete model_dir_;
  }

  client::PanoramaShape Shape() const {
    client::PanoramaShape s;
    s.feature_dim = model_->config().visual_feature_dim;
    s.max_per_view = model_->config().objects_per_view;
    s.width = model_->config().image_width;
    s.height = model_->config().image_height;
    return s;
  }

  // embertd on a Unix socket and an ephemeral TCP port, plus `extra` flags
  EmbertdProcess StartServer(std::vector<std::string> extra = {}, const std::string& log_level = "warn",
                             const std::string& model_dir = *model_dir_) {
    std::string sock = testing::FreshDir("sock") + "/embertd.sock";
    std::vector<std::string> args = {
        "--model-dir",  model_dir,  "--threads",   "1",           "--listen",
        "unix:" + sock, "--listen", "127.0.0.1:0", "--log-level", log_level,
    };
    args.insert(args.end(), extra.begin(), extra.end());
    absl::StatusOr<EmbertdProcess> p = EmbertdProcess::Start(args);
    EXPECT_TRUE(p.ok()) << p.status();
    if (!p.ok()) std::abort();
    EXPECT_EQ(p->addresses().size(), 2u);
    return std::move(*p);
  }

  static std::unique_ptr<v1::Agent::Stub> Connect(const std::string& address) {
    auto channel = client::MakeChannel(address);
    EXPECT_TRUE(channel.ok());
    return v1::Agent::NewStub(*channel);
  }

  static v1::CreateSessionRequest CreateRequest(int variant) {
    v1::CreateSessionRequest r;
    r.set_goal(variant % 2 ? "put a clean apple in the fridge." : "slice the bread on the table.");
    r.add_instructions("walk to the counter on your left.");
    r.add_instructions(variant % 3 ? "pick up the apple." : "open the fridge and look inside.");
    return r;
  }

  static std::string Create(v1::Agent::Stub* stub, const v1::CreateSessionRequest& r,
                            grpc::Status* status = nullptr) {
    grpc::ClientContext ctx;
    v1::CreateSessionResponse response;
    grpc::Status s = stub->CreateSession(&ctx, r, &response);
    if (status != nullptr)
      *status = s;
    else
      EXPECT_TRUE(s.ok()) << s.error_message();
    return response.session_id();
  }

  static grpc::Status Step(v1::Agent::Stub* stub, const v1::StepRequest& r, v1::StepResponse* out) {
    grpc::ClientContext ctx;
    return stub->Step(&ctx, r, out);
  }

  // in-process reference for one session: the same requests through Model::Step
  struct Reference {
    model::Session session;
    std::vector<std::string> instructions;
    const model::Model* model;
  };
  Reference NewReference(const v1::CreateSessionRequest& r, const model::Model* m = model_) const {
    std::vector<std::string> instructions(r.instructions().begin(), r.instructions().end());
    auto s = m->NewSession(r.goal(), instructions);
    EXPECT_TRUE(s.ok());
    return {std::move(*s), instructions, m};
  }
  model::StepOutput ReferenceStep(Reference* ref, const v1::Panorama& p) const {
    panorama::PanoramaInput in;
    panorama::PanoramaToStepInput(p, &in);
    model::StepOutput out;
    EXPECT_TRUE(ref->model->Step(ref->session, in.input, &out).ok());
    return out;
  }

  // drives `sessions` sessions for `steps` steps each on `address`, all at
  // once from separate threads, and compares every output with the reference
  void RunAndCompare(const std::string& address, int sessions, int steps, uint64_t seed) {
    auto stub = Connect(address);
    std::vector<std::thread> threads;
    for (int i = 0; i < sessions; ++i) {
      threads.emplace_back([&, i] {
        std::mt19937_64 rng(seed + static_cast<uint64_t>(i));
        v1::CreateSessionRequest create = CreateRequest(i);
        Reference ref = NewReference(create);
        v1::StepRequest step;
        step.set_session_id(Create(stub.get(), create));
        step.set_include_tensors(true);
        for (int t = 0; t < steps; ++t) {
          *step.mutable_panorama() = client::RandomPanorama(Shape(), rng);
          v1::StepResponse response;
          grpc::Status s = Step(stub.get(), step, &response);
          ASSERT_TRUE(s.ok()) << s.error_message();
          ExpectSameOutput(ReferenceStep(&ref, step.panorama()), response, model_->config());
          const v1::StepTiming& timing = response.timing();
          EXPECT_GE(timing.batch_size(), 1u);
          EXPECT_GT(timing.model_ms(), 0.0);
          EXPECT_GE(timing.server_ms(), timing.model_ms() + timing.queue_ms() - 1e-3);
          step.mutable_last_action_result()->set_action(response.action());
          step.mutable_last_action_result()->set_success(true);
        }
      });
    }
    for (std::thread& t : threads) t.join();
  }

  static std::string* model_dir_;
  static model::Model* model_;
};

std::string* EmbertdTest::model_dir_ = nullptr;
model::Model* EmbertdTest::model_ = nullptr;

TEST_F(EmbertdTest, UnbatchedOutputsEqualInProcessStepOnUnixAndTcp) {
  EmbertdProcess server = StartServer({"--max-batch", "1"});
  EXPECT_EQ(server.addresses()[0].rfind("unix:", 0), 0u);
  EXPECT_EQ(server.addresses()[1].rfind("127.0.0.1:", 0), 0u);
  for (const std::string& address : server.addresses()) RunAndCompare(address, 3, 6, 11);
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

TEST_F(EmbertdTest, BatchedConcurrentSessionsEqualInProcessStepAndStayIsolated) {
  // a long queue delay makes concurrent steps share batches. Model::StepBatch
  // gives each session exactly what Model::Step gives it alone (a row of the
  // model's products does not depend on the rows around it), so every float is
  // compared bit for bit; each session's reference runs alone, so any leak
  // between sessions would show.
  EmbertdProcess server = StartServer({"--max-batch", "8", "--max-queue-delay-us", "20000"});
  RunAndCompare(server.addresses()[0], 8, 5, 101);
  RunAndCompare(server.addresses()[1], 8, 3, 202);
  v1::ServerStats stats;
  {
    auto stub = Connect(server.addresses()[1]);
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.steps(), 8u * 5 + 8u * 3);
  uint64_t batched = 0;
  for (int k = 1; k < stats.batch_size_counts_size(); ++k) batched += stats.batch_size_counts(k);
  EXPECT_GT(batched, 0u) << "no step ran in a batch of two or more";
  EXPECT_EQ(stats.sessions_created(), 16u);
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// Every preset over the socket decides as the policy library does in
// process, bit for bit: random panoramas, outcomes reported as a simulator
// would (successes and failures with their reasons), a model with object tags
// and goals that name its classes, so that every rule has work. A session
// that names no policy runs the `embert` preset: its only revisions are the
// obstacle rule's and the interaction recovery's.
TEST_F(EmbertdTest, EveryPresetDecidesAsThePolicyLibraryInProcess) {
  absl::StatusOr<std::string> dir = testing::RandomModelDir(
      "tiny", 9, "PickupObject=1.5", "Apple,Sink,Fridge,DeskLamp",
      "PickupObject=Apple;PutObject=Sink+Fridge;OpenObject=Fridge;ToggleObjectOn=DeskLamp");
  ASSERT_TRUE(dir.ok()) << dir.status();
  absl::StatusOr<std::unique_ptr<model::Model>> loaded = model::Model::Load(*dir);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const model::Model& m = **loaded;
  const model::ModelConfig& c = m.config();
  EmbertdProcess server = StartServer({"--max-batch", "4", "--max-queue-delay-us", "3000"}, "warn", *dir);
  auto stub = Connect(server.addresses()[0]);
  const policy::FailureReason kReasons[] = {
      policy::FailureReason::kBlocked,          policy::FailureReason::kNotVisible,
      policy::FailureReason::kHandEmpty,        policy::FailureReason::kHandFull,
      policy::FailureReason::kReceptacleClosed, policy::FailureReason::kAlreadyOpen};
  std::map<std::string, uint64_t> counted;                // revisions by rule, from the responses
  std::map<std::string, std::set<std::string>> rules_of;  // preset -> rules that revised
  client::PanoramaShape shape;
  shape.feature_dim = c.visual_feature_dim;
  shape.max_per_view = c.objects_per_view;
  shape.width = c.image_width;
  shape.height = c.image_height;
  int k = 0;
  for (const std::string preset : {"", "embert", "guided", "network"}) {
    for (int session = 0; session < 3; ++session, ++k) {
      std::mt19937_64 rng(500 + static_cast<uint64_t>(k));
      v1::CreateSessionRequest create;
      create.set_goal(session % 2 ? "Put a washed apple in the fridge." : "Put the apple in the sink.");
      create.add_instructions("Walk to the counter.");
      create.add_instructions("Pick up the apple.");
      create.add_instructions("Put the apple in the sink.");
      create.mutable_options()->set_policy(preset);
      const std::string what = "preset '" + preset + "' session " + std::to_string(session);
      absl::StatusOr<std::unique_ptr<policy::StepPolicy>> rules =
          policy::StepPolicy::Create(c, *policy::Preset(preset.empty() ? "embert" : preset));
      ASSERT_TRUE(rules.ok()) << rules.status();
      std::vector<std::string> instructions(create.instructions().begin(), create.instructions().end());
      absl::StatusOr<model::Session> ref = m.NewSession(create.goal(), instructions);
      ASSERT_TRUE(ref.ok());
      instructions.push_back("stop.");
      policy::PolicyState state = (*rules)->NewState(create.goal(), instructions);
      v1::StepRequest step;
      step.set_session_id(Create(stub.get(), create));
      step.set_include_tensors(true);
      policy::Outcome outcome;
      for (int t = 0; t < 40; ++t) {
        // a failed action changes nothing: the simulator shows the same panorama again
        if (!outcome.reported || outcome.succeeded) {
          *step.mutable_panorama() = client::RandomPanorama(shape, rng);
        }
        v1::StepResponse r;
        grpc::Status gs = Step(stub.get(), step, &r);
        ASSERT_TRUE(gs.ok()) << what << " step " << t << ": " << gs.error_message();
        panorama::PanoramaInput in;
        panorama::PanoramaToStepInput(step.panorama(), &in);
        model::StepOutput out;
        policy::Decision d;
        ASSERT_TRUE(policy::RunStep(m, **rules, *ref, state, in.input, outcome, &out, &d).ok());
        ExpectSameDecision(d, out, r, c, what + " step " + std::to_string(t));
        std::set<std::string> seen;
        for (const v1::StepRevision& rev : r.revisions()) {
          rules_of[preset].insert(rev.rule());
          if (seen.insert(rev.rule()).second) ++counted[rev.rule()];
        }
        // the simulator's answer: a third of the actions fail, for one of the reasons
        const bool ok = std::uniform_int_distribution<int>(0, 2)(rng) > 0;
        const policy::FailureReason why = kReasons[std::uniform_int_distribution<int>(0, 5)(rng)];
        v1::ActionResult* result = step.mutable_last_action_result();
        result->set_action(r.action());
        result->set_success(ok);
        result->set_failure_reason(ok ? v1::FAILURE_REASON_UNSPECIFIED : static_cast<v1::FailureReason>(why));
        outcome = policy::Outcome{true, ok, d.action, ok ? policy::FailureReason::kNone : why};
      }
    }
  }
  const std::set<std::string> paper = {"obstacle", "interaction_recovery"};
  for (const std::string preset : {"", "embert"}) {
    EXPECT_EQ(rules_of[preset], paper) << "preset '" << preset << "'";
  }
  EXPECT_TRUE(rules_of["network"].empty());
  EXPECT_GE(rules_of["guided"].size(), 4u) << "the guided sessions left most rules idle";
  v1::ServerStats stats;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  const std::map<std::string, uint64_t> served(stats.revisions().begin(), stats.revisions().end());
  EXPECT_EQ(served, counted);
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// A client that carried out another action than the session's decision (a DAgger rollout's
// expert step) says so in last_action_result; the model's next step reads that action as its
// previous one, as Model::SetPrevious in process does, and not the decision.
TEST_F(EmbertdTest, AReportedActionOtherThanTheDecisionIsTheModelsPreviousAction) {
  EmbertdProcess server = StartServer();
  auto stub = Connect(server.addresses()[0]);
  const model::ModelConfig& c = model_->config();
  std::mt19937_64 rng(77);
  const v1::Panorama first = client::RandomPanorama(Shape(), rng),
                     second = client::RandomPanorama(Shape(), rng);
  v1::CreateSessionRequest create = CreateRequest(1);
  create.mutable_options()->set_policy("network");
  // session 0 reports its own decision, session 1 another action
  v1::StepResponse next[2];
  int decided = -1;
  for (int i = 0; i < 2; ++i) {
    v1::StepRequest step;
    step.set_session_id(Create(stub.get(), create));
    step.set_include_tensors(true);
    *step.mutable_panorama() = first;
    v1::StepResponse r;
    ASSERT_TRUE(Step(stub.get(), step, &r).ok());
    decided = static_cast<int>(r.action());
    v1::ActionResult* done = step.mutable_last_action_result();
    done->set_action(i == 0
                         ? r.action()
                         : (r.action() == v1::ACTION_LOOK_DOWN ? v1::ACTION_LOOK_UP : v1::ACTION_LOOK_DOWN));
    done->set_success(true);
    *step.mutable_panorama() = second;
    step.set_step(1);
    ASSERT_TRUE(Step(stub.get(), step, &next[i]).ok());
  }
  ASSERT_EQ(next[0].action_probs_size(), next[1].action_probs_size());
  bool differ = false;
  for (int k = 0; k < next[0].action_probs_size(); ++k)
    differ |= next[0].action_probs(k) != next[1].action_probs(k);
  EXPECT_TRUE(differ) << "the reported action did not reach the model";
  // in process: the decision applied, then SetPrevious with the reported action
  Reference ref = NewReference(create);
  ReferenceStep(&ref, first);
  const std::string reported = decided == v1::ACTION_LOOK_DOWN ? "LookUp" : "LookDown";
  const auto at = std::find(c.actions.begin(), c.actions.end(), reported);
  ASSERT_NE(at, c.actions.end());
  ASSERT_TRUE(model_->SetPrevious(ref.session, static_cast<int>(at - c.actions.begin())).ok());
  ExpectSameOutput(ReferenceStep(&ref, second), next[1], c);
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// A session's policy is checked at CreateSession: an unknown preset or rule,
// an option out of range, a preset or an override the server does not allow
// is INVALID_ARGUMENT naming it, and no session is created.
TEST_F(EmbertdTest, APolicyTheServerRefusesCreatesNoSession) {
  EmbertdProcess server = StartServer({"--policies", "embert", "guided"});
  auto stub = Connect(server.addresses()[0]);
  const auto refused = [&](const std::string& preset, const std::map<std::string, std::string>& options,
                           const std::string& says) {
    v1::CreateSessionRequest r = CreateRequest(0);
    r.mutable_options()->set_policy(preset);
    for (const auto& [key, value] : options) (*r.mutable_options()->mutable_policy_options())[key] = value;
    grpc::Status s;
    Create(stub.get(), r, &s);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << preset;
    EXPECT_NE(s.error_message().find(says), std::string::npos) << s.error_message();
  };
  refused("bogus", {}, "\"bogus\" is not one this server allows (embert, guided)");
  refused("network", {}, "\"network\" is not one this server allows");
  refused("", {{"nope", "on"}}, "'nope' is not a rule or rule option");
  refused("guided", {{"loop_escape.arrivals", "0"}}, "loop_escape.arrivals = 0 is outside [1, 1000]");
  refused("embert", {{"obstacle", "maybe"}}, "obstacle = 'maybe' is not on|off|true|false");
  v1::ServerStats stats;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.sessions_created(), 0u);
  EXPECT_EQ(stats.sessions_active(), 0u);
  EXPECT_EQ(stats.invalid_requests(), 5u);
  // an allowed preset with an override is fine
  v1::CreateSessionRequest ok = CreateRequest(1);
  ok.mutable_options()->set_policy("guided");
  (*ok.mutable_options()->mutable_policy_options())["loop_escape.arrivals"] = "2";
  grpc::Status s;
  Create(stub.get(), ok, &s);
  EXPECT_TRUE(s.ok()) << s.error_message();
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();

  EmbertdProcess strict = StartServer({"--policy", "guided", "--policy-overrides", "false"});
  stub = Connect(strict.addresses()[0]);
  refused("", {{"loop_escape", "off"}}, "does not allow policy overrides");
  v1::ModelInfo info;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetModelInfo(&ctx, {}, &info).ok());
  }
  EXPECT_EQ(info.default_policy(), "guided");
  EXPECT_FALSE(info.limits().policy_overrides_allowed());
  EXPECT_EQ(info.policy_options().at("loop_escape"), "on");
  EXPECT_EQ(info.policy_options().at("instruction_stall.steps"), "40");
  EXPECT_EQ(info.policy_options().size(), policy::OptionKeys().size());
  stub.reset();
  EXPECT_EQ(strict.Stop(SIGTERM), 0) << strict.Log();
}

// StepRequest.step makes a Step safe to retry: the step the session applied
// last, sent again, is answered with its stored response and not applied a
// second time; any other index is FAILED_PRECONDITION naming both.
TEST_F(EmbertdTest, ARetriedStepIsAnsweredFromItsStoredResponseAndAppliedOnce) {
  EmbertdProcess server = StartServer();
  auto stub = Connect(server.addresses()[0]);
  std::mt19937_64 rng(31);
  v1::StepRequest step;
  step.set_session_id(Create(stub.get(), CreateRequest(1)));
  *step.mutable_panorama() = client::RandomPanorama(Shape(), rng);
  step.set_step(0);
  v1::StepResponse first, again;
  ASSERT_TRUE(Step(stub.get(), step, &first).ok());
  ASSERT_TRUE(Step(stub.get(), step, &again).ok());
  EXPECT_EQ(again.SerializeAsString(), first.SerializeAsString());  // the stored answer, timing included
  const auto steps_taken = [&] {
    grpc::ClientContext ctx;
    v1::GetSessionRequest g;
    g.set_session_id(step.session_id());
    v1::SessionInfo info;
    EXPECT_TRUE(stub->GetSession(&ctx, g, &info).ok());
    return info.steps();
  };
  EXPECT_EQ(steps_taken(), 1u);
  // the next step, then its retry
  step.mutable_last_action_result()->set_action(first.action());
  step.mutable_last_action_result()->set_success(true);
  *step.mutable_panorama() = client::RandomPanorama(Shape(), rng);
  step.set_step(1);
  v1::StepResponse second, second_again;
  ASSERT_TRUE(Step(stub.get(), step, &second).ok());
  EXPECT_EQ(second.step(), 1u);
  ASSERT_TRUE(Step(stub.get(), step, &second_again).ok());
  EXPECT_EQ(second_again.SerializeAsString(), second.SerializeAsString());
  EXPECT_EQ(steps_taken(), 2u);
  // an older or a later index is refused, and nothing changes
  for (uint32_t wrong : {0u, 5u}) {
    step.set_step(wrong);
    v1::StepResponse r;
    grpc::Status s = Step(stub.get(), step, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << wrong;
    EXPECT_NE(
        s.error_message().find("step = " + std::to_string(wrong) + ", but the session's next step is 2"),
        std::string::npos)
        << s.error_message();
  }
  EXPECT_EQ(steps_taken(), 2u);
  // without an index there is no check
  step.clear_step();
  step.mutable_last_action_result()->set_action(second.action());
  v1::StepResponse third;
  ASSERT_TRUE(Step(stub.get(), step, &third).ok());
  EXPECT_EQ(third.step(), 2u);
  v1::ServerStats stats;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.steps_replayed(), 2u);
  EXPECT_EQ(stats.steps(), 3u);
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// The outputs of two runs of one step agree bit for bit.
void ExpectSameStep(const v1::StepResponse& a, const v1::StepResponse& b, const std::string& what) {
  EXPECT_EQ(a.step(), b.step()) << what;
  EXPECT_EQ(a.action(), b.action()) << what;
  EXPECT_TRUE(SameBits(a.action_probs(), b.action_probs())) << what << ": action_probs";
  EXPECT_TRUE(SameBits(a.object_logits(), b.object_logits())) << what << ": object_logits";
  EXPECT_TRUE(SameBits(a.state(), b.state())) << what << ": state";
  EXPECT_EQ(a.instruction_index(), b.instruction_index()) << what;
  EXPECT_EQ(a.revisions_size(), b.revisions_size()) << what;
}

// Sessions in a state_dir survive a kill -9: after the restart each one's
// retried last step is answered from its stored response, and its next steps
// give the outputs an uninterrupted server gives, bit for bit.
TEST_F(EmbertdTest, SessionsSurviveAKillBitForBit) {
  constexpr int kSessions = 3, kSteps = 10, kBeforeKill = 5;
  // the panoramas of session i, step t
  auto panorama = [&](int i, int t) {
    std::mt19937_64 rng(1000 * static_cast<uint64_t>(i) + static_cast<uint64_t>(t));
    return client::RandomPanorama(Shape(), rng);
  };
  auto request = [&](const std::string& id, int i, int t, const v1::StepResponse* previous) {
    v1::StepRequest r;
    r.set_session_id(id);
    r.set_include_tensors(true);
    r.set_step(static_cast<uint32_t>(t));
    *r.mutable_panorama() = panorama(i, t);
    if (previous != nullptr) {
      r.mutable_last_action_result()->set_action(previous->action());
      r.mutable_last_action_result()->set_success(t % 3 != 0);
    }
    return r;
  };
  // uninterrupted, under the default (embert) policy
  std::vector<std::vector<v1::StepResponse>> expected(kSessions, std::vector<v1::StepResponse>(kSteps));
  {
    EmbertdProcess plain = StartServer();
    auto stub = Connect(plain.addresses()[0]);
    for (int i = 0; i < kSessions; ++i) {
      const std::string id = Create(stub.get(), CreateRequest(i));
      for (int t = 0; t < kSteps; ++t) {
        ASSERT_TRUE(
            Step(stub.get(), request(id, i, t, t > 0 ? &expected[i][t - 1] : nullptr), &expected[i][t]).ok());
      }
    }
  }
  const std::string state = testing::FreshDir("state");
  std::vector<std::string> ids;
  std::vector<std::vector<v1::StepResponse>> got(kSessions, std::vector<v1::StepResponse>(kSteps));
  {
    EmbertdProcess durable = StartServer({"--state-dir", state});
    auto stub = Connect(durable.addresses()[0]);
    for (int i = 0; i < kSessions; ++i) {
      ids.push_back(Create(stub.get(), CreateRequest(i)));
      for (int t = 0; t < kBeforeKill; ++t) {
        ASSERT_TRUE(
            Step(stub.get(), request(ids[i], i, t, t > 0 ? &got[i][t - 1] : nullptr), &got[i][t]).ok());
      }
    }
    EXPECT_EQ(durable.Stop(SIGKILL), 128 + SIGKILL);
  }
  EmbertdProcess restarted = StartServer({"--state-dir", state}, "info");
  auto stub = Connect(restarted.addresses()[0]);
  for (int i = 0; i < kSessions; ++i) {
    // the client did not see the answer to its last step: it sends it again
    const int t = kBeforeKill - 1;
    v1::StepResponse replayed;
    grpc::Status again = Step(stub.get(), request(ids[i], i, t, t > 0 ? &got[i][t - 1] : nullptr), &replayed);
    ASSERT_TRUE(again.ok()) << again.error_message() << "\n" << restarted.Log();
    EXPECT_EQ(replayed.SerializeAsString(), got[i][t].SerializeAsString()) << "session " << i;
    for (int u = kBeforeKill; u < kSteps; ++u) {
      grpc::Status s = Step(stub.get(), request(ids[i], i, u, &got[i][u - 1]), &got[i][u]);
      ASSERT_TRUE(s.ok()) << s.error_message();
    }
    for (int u = 0; u < kSteps; ++u) {
      ExpectSameStep(got[i][u], expected[i][u],
                     "session " + std::to_string(i) + " step " + std::to_string(u));
    }
  }
  v1::ServerStats stats;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.sessions_restored(), static_cast<uint64_t>(kSessions));
  EXPECT_EQ(stats.steps_replayed(), static_cast<uint64_t>(kSessions));
  EXPECT_GT(stats.state_bytes(), 0u);
  EXPECT_NE(restarted.Log().find("event=session_restored session=" + ids[0]), std::string::npos);
  // reading a session writes nothing to the state_dir
  {
    grpc::ClientContext ctx;
    v1::GetSessionRequest g;
    g.set_session_id(ids[1]);
    v1::SessionInfo info;
    ASSERT_TRUE(stub->GetSession(&ctx, g, &info).ok());
    EXPECT_EQ(info.steps(), static_cast<uint32_t>(kSteps));
    grpc::ClientContext again;
    v1::ServerStats after;
    ASSERT_TRUE(stub->GetStats(&again, {}, &after).ok());
    EXPECT_EQ(after.state_syncs(), stats.state_syncs());
    EXPECT_EQ(after.state_bytes(), stats.state_bytes());
  }
  // a closed session's log goes with it
  {
    grpc::ClientContext ctx;
    v1::CloseSessionRequest close;
    close.set_session_id(ids[0]);
    v1::CloseSessionResponse closed;
    ASSERT_TRUE(stub->CloseSession(&ctx, close, &closed).ok());
  }
  EXPECT_FALSE(std::filesystem::exists(state + "/sessions/" + ids[0] + ".log"));
  EXPECT_TRUE(std::filesystem::exists(state + "/sessions/" + ids[1] + ".log"));
  stub.reset();
  EXPECT_EQ(restarted.Stop(SIGTERM), 0) << restarted.Log();
}

// A log whose tail is torn is cut back to its last good record; one whose
// first record fails its checksum, or that is not a log at all, is dropped;
// each is said in the log and the server starts.
TEST_F(EmbertdTest, ATruncatedOrCorruptStateFileIsCutBackOrDroppedAndSaidSo) {
  const std::string state = testing::FreshDir("state");
  std::vector<std::string> ids;
  for (const std::string durability : {"step", "interval"}) {
    EmbertdProcess server = StartServer({"--state-dir", state, "--durability", durability});
    auto stub = Connect(server.addresses()[0]);
    std::mt19937_64 rng(5);
    const std::string id = Create(stub.get(), CreateRequest(ids.size()));
    ids.push_back(id);
    for (int t = 0; t < 3; ++t) {
      v1::StepRequest step;
      step.set_session_id(id);
      *step.mutable_panorama() = client::RandomPanorama(Shape(), rng);
      v1::StepResponse r;
      ASSERT_TRUE(Step(stub.get(), step, &r).ok());
    }
    stub.reset();
    // interval: the records were written before each answer, so a kill loses none
    EXPECT_EQ(server.Stop(durability == "step" ? SIGTERM : SIGKILL),
              durability == "step" ? 0 : 128 + SIGKILL);
  }
  const std::string torn = state + "/sessions/" + ids[0] + ".log";
  const std::string corrupt = state + "/sessions/" + ids[1] + ".log";
  std::filesystem::resize_file(torn, std::filesystem::file_size(torn) - 7);
  {
    std::fstream f(corrupt, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(40);
    char c = 0;
    f.read(&c, 1);
    f.seekp(40);
    c = static_cast<char>(c ^ 0x5a);
    f.write(&c, 1);
  }
  { std::ofstream(state + "/sessions/" + std::string(32, 'f') + ".log") << "not a log at all"; }

  EmbertdProcess server = StartServer({"--state-dir", state}, "info");
  const std::string log = server.Log();
  EXPECT_NE(log.find("event=session_log_repaired detail=\"" + ids[0] + ".log: a record at byte "),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("restored to step 2"), std::string::npos) << log;
  EXPECT_NE(
      log.find("event=session_dropped detail=\"" + ids[1] + ".log: the record at byte 0 fails its checksum"),
      std::string::npos)
      << log;
  EXPECT_NE(
      log.find("event=session_dropped detail=\"" + std::string(32, 'f') + ".log: no record magic at byte 0"),
      std::string::npos)
      << log;
  auto stub = Connect(server.addresses()[0]);
  auto steps_of = [&](const std::string& id, grpc::Status* status) {
    grpc::ClientContext ctx;
    v1::GetSessionRequest g;
    g.set_session_id(id);
    v1::SessionInfo info;
    *status = stub->GetSession(&ctx, g, &info);
    return info.steps();
  };
  grpc::Status s;
  EXPECT_EQ(steps_of(ids[0], &s), 2u);
  EXPECT_TRUE(s.ok()) << s.error_message();
  steps_of(ids[1], &s);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_FALSE(std::filesystem::exists(corrupt));
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0);
}

// A failure reason this server does not know (a newer simulator's) reads as
// unspecified and is counted; the step is served.
TEST_F(EmbertdTest, AnUnknownFailureReasonIsCountedNotFatal) {
  EmbertdProcess server = StartServer();
  auto stub = Connect(server.addresses()[0]);
  std::mt19937_64 rng(77);
  v1::StepRequest step;
  step.set_session_id(Create(stub.get(), CreateRequest(0)));
  *step.mutable_panorama() = client::RandomPanorama(Shape(), rng);
  v1::StepResponse r;
  ASSERT_TRUE(Step(stub.get(), step, &r).ok());
  step.mutable_last_action_result()->set_action(r.action());
  step.mutable_last_action_result()->set_success(false);
  step.mutable_last_action_result()->set_failure_reason(static_cast<v1::FailureReason>(999));
  grpc::Status s = Step(stub.get(), step, &r);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(r.timing().batch_size(), 0u);  // the embert preset's recovery took it
  v1::ServerStats stats;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.unknown_failure_reasons(), 1u);
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

TEST_F(EmbertdTest, InvalidStepsLeaveTheSessionUntouched) {
  EmbertdProcess server = StartServer();
  auto stub = Connect(server.addresses()[1]);
  std::mt19937_64 rng(7);
  v1::CreateSessionRequest create = CreateRequest(0);
  Reference ref = NewReference(create);
  v1::StepRequest good;
  good.set_session_id(Create(stub.get(), create));
  good.set_include_tensors(true);
  const int fdim = model_->config().visual_feature_dim;
  const int front_max = model_->config().objects_per_view[0];

  // each edit breaks one rule; the message names the field and the limit
  struct Case {
    std::function<void(v1::StepRequest*)> edit;
    std::string expect;
  };
  std::vector<Case> cases = {
      {[](v1::StepRequest* r) { r->mutable_panorama()->mutable_views()->RemoveLast(); },
       "panorama.views has 3 views"},
      {[&](v1::StepRequest* r) {
         auto* v = r->mutable_panorama()->mutable_views(0);
         while (v->detections_size() <= front_max) *v->add_detections() = v->detections(0);
       },
       "limit for this view is " + std::to_string(front_max)},
      {[](v1::StepRequest* r) {
         r->mutable_panorama()->mutable_views(0)->mutable_detections(0)->add_features(1);
       },
       "visual_feature_dim is " + std::to_string(fdim)},
      {[](v1::StepRequest* r) {
         r->mutable_panorama()->mutable_views(0)->mutable_detections(0)->mutable_box()->set_x2(1e9f);
       },
       "box.x2 = 1e+09 is outside"},
      {[](v1::StepRequest* r) {
         r->mutable_panorama()->mutable_views(0)->mutable_detections(0)->mutable_box()->set_y1(std::nanf(""));
       },
       "box.y1 = nan is not finite"},
      {[](v1::StepRequest* r) {
         r->mutable_panorama()->mutable_views(0)->mutable_detections(0)->set_score(-0.5f);
       },
       "score = -0.5 is outside [0, 1]"},
      {[](v1::StepRequest* r) { r->mutable_panorama()->set_width(640); }, "panorama.width = 640"},
      {[](v1::StepRequest* r) {
         v1::Box* b = r->mutable_panorama()->mutable_views(3)->mutable_detections(0)->mutable_box();
         b->set_x1(1);
         b->set_x2(0);
       },
       "box.x2 = 0 is outside [1, 300]"},
      {[](v1::StepRequest* r) { r->clear_panorama(); }, "panorama is missing"},
      {[](v1::StepRequest* r) { r->set_session_id("nope"); }, "session_id = \"nope\""},
  };
  for (int t = 0; t < 2; ++t) {
    *good.mutable_panorama() = client::RandomPanorama(Shape(), rng, /*full=*/true);
    for (const Case& c : cases) {
      v1::StepRequest bad = good;
      c.edit(&bad);
      v1::StepResponse r;
      grpc::Status s = Step(stub.get(), bad, &r);
      EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.expect;
      EXPECT_NE(s.error_message().find(c.expect), std::string::npos)
          << s.error_message() << " lacks " << c.expect;
    }
    v1::StepResponse r;
    ASSERT_TRUE(Step(stub.get(), good, &r).ok());
    ExpectSameOutput(ReferenceStep(&ref, good.panorama()), r, model_->config());
  }
  grpc::ClientContext ctx;
  v1::GetSessionRequest get;
  get.set_session_id(good.session_id());
  v1::SessionInfo info;
  ASSERT_TRUE(stub->GetSession(&ctx, get, &info).ok());
  EXPECT_EQ(info.steps(), 2u);

  // creation rules
  v1::CreateSessionRequest empty = create;
  empty.clear_instructions();
  grpc::Status s;
  Create(stub.get(), empty, &s);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("instructions has 0 entries"), std::string::npos);
  v1::CreateSessionRequest huge = create;
  huge.set_goal(std::string(5000, 'a'));
  Create(stub.get(), huge, &s);
  EXPECT_NE(s.error_message().find("goal has 5000 chars; the limit is 2000"), std::string::npos)
      << s.error_message();
}

// [CLS] goal [SEP] instruction [SEP] must fit the model's max_text_length: a text that does
// not is refused with the limit and the count, never cut (it was, silently)
TEST_F(EmbertdTest, TextLongerThanTheModelsLimitIsRefusedNotCut) {
  EmbertdProcess server = StartServer();
  auto stub = Connect(server.addresses()[0]);
  const int limit = model_->config().max_text_length;
  auto words = [](int n, const std::string& w) {
    std::string s;
    for (int i = 0; i < n; ++i) s += (i ? " " : "") + w;
    return s;
  };
  // "a" and "b" are one token each (a word piece or [UNK])
  ASSERT_EQ(model::Tokenizer::BasicTokenize(words(5, "a")).size(), 5u);
  v1::CreateSessionRequest r;
  r.set_goal(words(limit - 3 - 1, "a"));
  r.add_instructions("b");
  r.add_instructions(words(2, "b"));
  grpc::Status s;
  Create(stub.get(), r, &s);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(
      s.error_message().find("[CLS] goal [SEP] instructions[1] [SEP] is " + std::to_string(limit + 1) +
                             " tokens (goal " + std::to_string(limit - 4) +
                             ", instruction 2); the model's max_text_length is " + std::to_string(limit)),
      std::string::npos)
      << s.error_message();
  // the appended "stop." counts too (two tokens)
  r.clear_instructions();
  r.add_instructions("b");
  r.set_goal(words(limit - 4, "a"));
  Create(stub.get(), r, &s);
  EXPECT_NE(s.error_message().find("[CLS] goal [SEP] \"stop.\" [SEP] is " + std::to_string(limit + 1)),
            std::string::npos)
      << s.error_message();
  // exactly the limit fits
  r.set_goal(words(limit - 5, "a"));
  std::string id = Create(stub.get(), r, &s);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(id.size(), 32u);
  v1::ServerStats stats;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.sessions_created(), 1u);
  EXPECT_EQ(stats.invalid_requests(), 2u);
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// A finite but huge feature (1e20) once passed validation; the step answered OK with NaN
// probabilities and state, and the session's next clean steps were NaN too. It is refused,
// and the session's next steps are those of a session that never saw it.
TEST_F(EmbertdTest, HugeFeaturesAreRefusedAndTheSessionStaysClean) {
  EmbertdProcess server = StartServer();
  auto stub = Connect(server.addresses()[0]);
  std::mt19937_64 rng(21);
  v1::CreateSessionRequest create = CreateRequest(1);
  Reference ref = NewReference(create);
  v1::StepRequest step;
  step.set_session_id(Create(stub.get(), create));
  step.set_include_tensors(true);
  for (int t = 0; t < 10; ++t) {
    *step.mutable_panorama() = client::RandomPanorama(Shape(), rng, /*full=*/true);
    v1::StepResponse r;
    if (t == 1) {
      v1::StepRequest bad = step;
      bad.mutable_panorama()->mutable_views(0)->mutable_detections(0)->set_features(0, 1e20f);
      grpc::Status s = Step(stub.get(), bad, &r);
      EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
      EXPECT_NE(s.error_message().find("panorama.views[0].detections[0].features[0] = 1e+20 is outside "
                                       "[-10000, 10000]"),
                std::string::npos)
          << s.error_message();
    }
    grpc::Status s = Step(stub.get(), step, &r);
    ASSERT_TRUE(s.ok()) << s.error_message();
    for (float p : r.action_probs()) ASSERT_TRUE(std::isfinite(p)) << "step " << t;
    for (float h : r.state()) ASSERT_TRUE(std::isfinite(h)) << "step " << t;
    ExpectSameOutput(ReferenceStep(&ref, step.panorama()), r, model_->config());
    step.mutable_last_action_result()->set_action(r.action());
    step.mutable_last_action_result()->set_success(true);
  }
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// A copy of the test model whose object projection is scaled by 1e30: any detection
// overflows the network (the visual pass's layer norms give NaN), a panorama without
// detections does not.
std::string OverflowingModelDir(const std::string& source) {
  const std::string dir = testing::FreshDir("overflowing_model");
  for (const char* f : {"config.json", "vocab.txt"}) {
    std::filesystem::copy_file(source + "/" + f, dir + "/" + f);
  }
  auto file = model::SafetensorsFile::Open(source + "/model.safetensors");
  EXPECT_TRUE(file.ok()) << file.status();
  model::SafetensorsWriter out;
  int scaled = 0;
  for (const model::TensorInfo& t : (*file)->tensors()) {
    std::vector<float> values = *(*file)->ReadFloat(t.name);
    if (t.name.find("img_projection.weight") != std::string::npos) {
      for (float& v : values) v *= 1e30f;
      ++scaled;
    }
    out.Add(t.name, t.shape, values);
  }
  EXPECT_EQ(scaled, 1);
  EXPECT_TRUE(out.Write(dir + "/model.safetensors").ok());
  return dir;
}

// When the network's output of a step is not finite anyway, the step fails with INTERNAL
// naming it, the session is left as it was before the step (memory, instruction, previous
// action, policy state and step count), the counter says so, and the session's later
// steps are bit for bit those of a session that never took the failed one.
TEST_F(EmbertdTest, ANonFiniteStepFailsAndLeavesTheSessionAsItWas) {
  const std::string dir = OverflowingModelDir(*model_dir_);
  auto loaded = model::Model::Load(dir);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const model::Model& m = **loaded;
  EmbertdProcess server = StartServer({"--max-batch", "1"}, "warn", dir);
  auto stub = Connect(server.addresses()[0]);
  std::mt19937_64 rng(22);
  v1::CreateSessionRequest create = CreateRequest(0);
  Reference ref = NewReference(create, &m);
  v1::StepRequest step;
  step.set_session_id(Create(stub.get(), create));
  step.set_include_tensors(true);
  v1::Panorama empty;
  for (int v = 0; v < 4; ++v) empty.add_views();
  const int steps = m.config().decoder_mem_len + 3;  // the failed step comes with the memory ring full
  for (int t = 0; t < steps; ++t) {
    v1::StepResponse r;
    if (t == steps - 3) {
      v1::StepRequest bad = step;
      *bad.mutable_panorama() = client::RandomPanorama(Shape(), rng, /*full=*/true);
      grpc::Status s = Step(stub.get(), bad, &r);
      EXPECT_EQ(s.error_code(), grpc::StatusCode::INTERNAL) << s.error_message();
      EXPECT_NE(s.error_message().find("is not finite; the session is left as it was before the step"),
                std::string::npos)
          << s.error_message();
      grpc::ClientContext ctx;
      v1::GetSessionRequest get;
      get.set_session_id(step.session_id());
      v1::SessionInfo info;
      ASSERT_TRUE(stub->GetSession(&ctx, get, &info).ok());
      EXPECT_EQ(info.steps(), static_cast<uint32_t>(t));
    }
    *step.mutable_panorama() = empty;
    grpc::Status s = Step(stub.get(), step, &r);
    ASSERT_TRUE(s.ok()) << "step " << t << ": " << s.error_message();
    for (float p : r.action_probs()) ASSERT_TRUE(std::isfinite(p)) << "step " << t;
    ExpectSameOutput(ReferenceStep(&ref, step.panorama()), r, m.config());
    step.mutable_last_action_result()->set_action(r.action());
    step.mutable_last_action_result()->set_success(true);
  }
  v1::ServerStats stats;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.nonfinite_steps(), 1u);
  EXPECT_EQ(stats.step_errors(), 1u);
  EXPECT_EQ(stats.steps(), static_cast<uint64_t>(steps));
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// A Step whose deadline passed, or whose client cancelled it, while it waited for its batch
// was still applied, and a retry applied it again. It is answered DEADLINE_EXCEEDED or
// CANCELLED and never applied: the retry is the session's first step.
TEST_F(EmbertdTest, StepsPastTheirDeadlineOrCancelledAreNotApplied) {
  // a batch of up to 4 waits 1 s for companions: the three steps below share one
  EmbertdProcess server = StartServer({"--max-batch", "4", "--max-queue-delay-us", "1000000"});
  auto stub = Connect(server.addresses()[0]);
  std::mt19937_64 rng(31);
  std::vector<v1::CreateSessionRequest> creates = {CreateRequest(0), CreateRequest(1), CreateRequest(2)};
  std::vector<v1::StepRequest> steps(3);
  for (int i = 0; i < 3; ++i) {
    steps[i].set_session_id(Create(stub.get(), creates[i]));
    steps[i].set_include_tensors(true);
    *steps[i].mutable_panorama() = client::RandomPanorama(Shape(), rng);
  }
  grpc::Status late, cancelled, kept;
  v1::StepResponse late_r, cancelled_r, kept_r;
  grpc::ClientContext cancel_ctx;
  std::thread a([&] {
    grpc::ClientContext ctx;
    ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Milliseconds(200)));
    late = stub->Step(&ctx, steps[0], &late_r);
  });
  std::thread b([&] { cancelled = stub->Step(&cancel_ctx, steps[1], &cancelled_r); });
  std::thread c([&] {
    grpc::ClientContext ctx;
    ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(20)));
    kept = stub->Step(&ctx, steps[2], &kept_r);
  });
  absl::SleepFor(absl::Milliseconds(300));
  cancel_ctx.TryCancel();
  a.join();
  b.join();
  c.join();  // the batch has run: the other two were in it
  EXPECT_EQ(late.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << late.error_message();
  EXPECT_EQ(cancelled.error_code(), grpc::StatusCode::CANCELLED) << cancelled.error_message();
  ASSERT_TRUE(kept.ok()) << kept.error_message();
  auto steps_of = [&](const std::string& id) {
    grpc::ClientContext ctx;
    v1::GetSessionRequest get;
    get.set_session_id(id);
    v1::SessionInfo info;
    EXPECT_TRUE(stub->GetSession(&ctx, get, &info).ok());
    return info.steps();
  };
  EXPECT_EQ(steps_of(steps[0].session_id()), 0u);
  EXPECT_EQ(steps_of(steps[1].session_id()), 0u);
  EXPECT_EQ(steps_of(steps[2].session_id()), 1u);
  // the retries are each session's first step, bit for bit
  for (int i = 0; i < 2; ++i) {
    Reference ref = NewReference(creates[i]);
    v1::StepResponse r;
    grpc::Status s = Step(stub.get(), steps[i], &r);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(r.step(), 0u);
    ExpectSameOutput(ReferenceStep(&ref, steps[i].panorama()), r, model_->config());
    EXPECT_EQ(steps_of(steps[i].session_id()), 1u);
  }
  v1::ServerStats stats;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.steps(), 3u);
  EXPECT_EQ(stats.step_errors(), 2u);
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// A gzip-compressed request was inflated whole before any size check: 128 KB on the wire
// made embertd hold the 128 MB it inflates to (and parse it). Compressed requests are refused
// before they are inflated; the same request uncompressed is served.
TEST_F(EmbertdTest, CompressedRequestsAreRefusedBeforeTheyAreInflated) {
  EmbertdProcess server = StartServer();
  // the client's own limit would stop the request first
  auto stub = v1::Agent::NewStub(embert::testing::UnlimitedChannel(server.addresses()[0]));
  v1::CreateSessionRequest small = CreateRequest(0);
  Create(stub.get(), small);  // warm: the first calls' allocations are not the request's
  ASSERT_TRUE(embert::testing::ResetPeakResident(server.pid()));
  const int64_t before = embert::testing::PeakResidentBytes(server.pid());
  ASSERT_GT(before, 0);
  v1::CreateSessionRequest bomb = small;
  bomb.set_goal(std::string(128 << 20, 'a'));  // deflates to about 128 KB
  for (const v1::CreateSessionRequest* r : {&bomb, &small}) {
    grpc::ClientContext ctx;
    ctx.set_compression_algorithm(GRPC_COMPRESS_GZIP);
    v1::CreateSessionResponse response;
    grpc::Status s = stub->CreateSession(&ctx, *r, &response);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNIMPLEMENTED) << s.error_message();
    EXPECT_NE(s.error_message().find("'gzip' is disabled"), std::string::npos) << s.error_message();
  }
  const int64_t grown = embert::testing::PeakResidentBytes(server.pid()) - before;
  EXPECT_LT(grown, 16 << 20) << "embertd's peak memory grew by " << grown / (1 << 20) << " MB";
  grpc::Status s;
  Create(stub.get(), small, &s);
  EXPECT_TRUE(s.ok()) << s.error_message();
  stub.reset();
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
}

// A second embertd on the same Unix socket path once took it over and deleted it on exit,
// leaving the first unreachable there; on the same TCP port it shared the port
// (SO_REUSEPORT). It refuses to start, and the first keeps serving. A stale socket file
// (nothing answers) is replaced.
TEST_F(EmbertdTest, ASecondServerOnTheSameAddressRefusesToStart) {
  const std::string sock = testing::FreshDir("shared_sock") + "/embertd.sock";
  std::vector<std::string> base = {"--model-dir", *model_dir_, "--threads", "1", "--log-level", "warn"};
  auto with = [&](std::vector<std::string> listen) {
    std::vector<std::string> args = base;
    for (const std::string& a : listen) args.insert(args.end(), {"--listen", a});
    return args;
  };
  absl::StatusOr<EmbertdProcess> first = EmbertdProcess::Start(with({"unix:" + sock, "127.0.0.1:0"}));
  ASSERT_TRUE(first.ok()) << first.status();
  auto stub = Connect("unix:" + sock);
  auto serves = [&] {
    grpc::ClientContext ctx;
    ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
    v1::ModelInfo info;
    return stub->GetModelInfo(&ctx, {}, &info).ok();
  };
  ASSERT_TRUE(serves());
  for (const std::string& taken : {"unix:" + sock, first->addresses()[1]}) {
    absl::StatusOr<EmbertdProcess> second = EmbertdProcess::Start(with({taken}));
    ASSERT_FALSE(second.ok()) << taken << " was taken over";
    const std::string says(second.status().message());
    EXPECT_NE(says.find("exited (status 256)"), std::string::npos) << says;  // exit code 1
    EXPECT_NE(says.find("event=listen_failed"), std::string::npos) << says;
    EXPECT_NE(says.find(taken), std::string::npos) << says;
    EXPECT_TRUE(std::filesystem::exists(sock));
    EXPECT_TRUE(serves()) << "the first server is unreachable after " << taken;
  }
  stub.reset();
  EXPECT_EQ(first->Stop(SIGTERM), 0) << first->Log();
  // a socket file nobody listens on is stale: it is replaced
  {
    int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, sock.c_str(), sizeof(addr.sun_path) - 1);
    std::filesystem::remove(sock);
    ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    close(fd);
  }
  ASSERT_TRUE(std::filesystem::is_socket(sock));
  absl::StatusOr<EmbertdProcess> third = EmbertdProcess::Start(with({"unix:" + sock}));
  ASSERT_TRUE(third.ok()) << third.status();
  stub = Connect("unix:" + sock);
  EXPECT_TRUE(serves());
  stub.reset();
  EXPECT_EQ(third->Stop(SIGTERM), 0) << third->Log();
}

// Bytes that do not parse as the request message got UNIMPLEMENTED with an empty message
// (gRPC's callback API replaces the handler on a parse failure) and protobuf wrote its own
// unformatted line to stderr. They are INVALID_ARGUMENT naming the message and the reason,
// counted, and every line the server logs is one of its key=value lines.
TEST_F(EmbertdTest, RequestsThatDoNotParseAreInvalidArgumentWithAMessage) {
  EmbertdProcess server = StartServer({}, "debug");
  auto channel = embert::testing::UnlimitedChannel(server.addresses()[0]);
  struct Case {
    std::string method, bytes, says;
  };
  const std::vector<Case> cases = {
      {"/embert.v1.Agent/Step", "\xff\xff\xff\xff",
       "the request (4 bytes) does not parse as embert.v1.StepRequest: malformed protobuf wire format"},
      {"/embert.v1.Agent/Step", std::string("\x0a\x02\xff\x00", 4),  // session_id, not UTF-8
       "does not parse as embert.v1.StepRequest: String field 'embert.v1.StepRequest.session_id' contains "
       "invalid UTF-8 data"},
      {"/embert.v1.Agent/CreateSession",
       "\x0a\x10"
       "ab",  // goal: 16 bytes announced, 2 sent
       "the request (4 bytes) does not parse as embert.v1.CreateSessionRequest"},
      {"/embert.v1.Agent/GetStats", "\x07", "does not parse as embert.v1.GetStatsRequest"},
  };
  for (const Case& c : cases) {
    grpc::Status s =
        embert::testing::RawUnaryCall(channel, c.method, embert::testing::BytesToBuffer(c.bytes));
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.method << ": " << s.error_message();
    EXPECT_NE(s.error_message().find(c.says), std::string::npos) << s.error_message() << " lacks " << c.says;
  }
  // a well-formed raw request is served
  v1::CreateSessionRequest create = CreateRequest(0);
  grpc::ByteBuffer reply;
  ASSERT_TRUE(embert::testing::RawUnaryCall(channel, "/embert.v1.Agent/CreateSession",
                                            embert::testing::BytesToBuffer(create.SerializeAsString()),
                                            GRPC_COMPRESS_NONE, &reply)
                  .ok());
  v1::CreateSessionResponse created;
  ASSERT_TRUE(grpc::SerializationTraits<v1::CreateSessionResponse>::Deserialize(&reply, &created).ok());
  EXPECT_EQ(created.session_id().size(), 32u);
  v1::ServerStats stats;
  {
    auto stub = v1::Agent::NewStub(channel);
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetStats(&ctx, {}, &stats).ok());
  }
  EXPECT_EQ(stats.invalid_requests(), 4u);
  EXPECT_EQ(server.Stop(SIGTERM), 0) << server.Log();
  const std::string log = server.Log();
  EXPECT_NE(log.find("event=protobuf_log"), std::string::npos) << log;
  for (absl::string_view line : absl::StrSplit(log, '\n', absl::SkipEmpty())) {
    EXPECT_TRUE(line.size() > 33 && absl::StartsWith(line, "ts=") && line[7] == '-' && line[13] == 'T' &&
                line.find(" level=") != absl::string_view::npos)
        << "an unformatted log line: " << line;
  }
}

TEST_F(EmbertdTest, SessionsLifecycleIdleExpiryAndNotFound) {
  EmbertdProcess server = StartServer({"--idle-timeout-s", "1"});
  auto stub = Connect(server.addresses()[0]);
  std::mt19937_64 rng(8);
  std::string id = Create(stub.get(), CreateRequest(0));
  std::string kept = Create(stub.get(), CreateRequest(1));
  v1::StepRequest step;
  step.set_session_id(kept);
  *step.mutable_panorama() = client::RandomPanorama(Shape(), rng);

  grpc::ClientContext ctx;
  v1::GetSessionRequest get;
  get.set_session_id(id);
  v1::SessionInfo info;
  ASSERT_TRUE(stub->GetSession(&ctx, get, &info).ok());
  EXPECT_EQ(info.steps(), 0u);
  EXPECT_EQ(info.num_instructions(), 3u);
  EXPECT_EQ(info.instructions(2), "stop.");
  EXPECT_GT(info.bytes(), 0u);
  EXPECT_EQ(info.idle_timeout_s(), 1u);

  // `kept` stays alive by stepping; `id` idles out
  for (int i = 0; i < 4; ++i) {
    absl::SleepFor(absl::Milliseconds(400));
    v1::StepResponse r;
    ASSERT_TRUE(Step(stub.get(), step, &r).ok()) << i;
  }
  grpc::ClientContext ctx2;
  grpc::Status s = stub->GetSession(&ctx2, get, &info);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(s.error_message().find("expired"), std::string::npos) << s.error_message();

  v1::CloseSessionRequest close;
  close.set_session_id(kept);
  v1::CloseSessionResponse closed;
  grpc::ClientContext ctx3;
  ASSERT_TRUE(stub->CloseSession(&ctx3, close, &closed).ok());
  EXPECT_EQ(closed.steps(), 4u);
  v1::StepResponse r;
  s = Step(stub.get(), step, &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  step.set_session_id(std::string(32, 'f'));
  EXPECT_EQ(Step(stub.get(), step, &r).error_code(), grpc::StatusCode::NOT_FOUND);

  grpc::ClientContext ctx4;
  v1::ServerStats stats;
  ASSERT_TRUE(stub->GetStats(&ctx4, {}, &stats).ok());
  EXPECT_EQ(stats.sessions_expired(), 1u);
  EXPECT_EQ(stats.sessions_closed(), 1u);
  EXPECT_EQ(stats.sessions_active(), 0u);
  EXPECT_EQ(stats.not_found(), 3u);
  EXPECT_EQ(stats.steps(), 4u);
  EXPECT_EQ(stats.step_latency().count(), 4u);
}

TEST_F(EmbertdTest, CapacityLimitsByCountAndBytes) {
  {
    EmbertdProcess server = StartServer({"--max-sessions", "3"});
    auto stub = Connect(server.addresses()[0]);
    for (int i = 0; i < 3; ++i) Create(stub.get(), CreateRequest(i));
    grpc::Status s;
    Create(stub.get(), CreateRequest(0), &s);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_NE(s.error_message().find("max_sessions = 3"), std::string::npos) << s.error_message();
  }
  EmbertdProcess server = StartServer({"--max-session-bytes", "1048576"});
  auto stub = Connect(server.addresses()[0]);
  grpc::Status s;
  int created = 0;
  while (created < 100000) {
    Create(stub.get(), CreateRequest(created), &s);
    if (!s.ok()) break;
    ++created;
  }
  EXPECT_GT(created, 0);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(s.error_message().find("max_session_bytes = 1048576"), std::string::npos) << s.error_message();
}

TEST_F(EmbertdTest, ModelInfo) {
  EmbertdProcess server = StartServer({"--max-batch", "4"});
  auto stub = Connect(server.addresses()[1]);
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(stub->GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.parameter_count(), model_->parameter_count());
  EXPECT_EQ(info.weight_dtype(), "F32");
  EXPECT_EQ(info.actions_size(), 13);
  EXPECT_EQ(info.actions(12), "Stop");
  EXPECT_EQ(static_cast<int>(info.visual_feature_dim()), model_->config().visual_feature_dim);
  EXPECT_EQ(info.config_json(), model::ModelConfigToJson(model_->config()));
  EXPECT_EQ(info.limits().max_batch(), 4u);
  // the daemon inherits this process's environment and CPU
  EXPECT_EQ(info.gemm_kernel(), model::GemmKernelName(model::ActiveGemmKernel()));
  EXPECT_EQ(info.weights(), "fp32");
}

TEST_F(EmbertdTest, ModelInfoSaysTheWeightsRunInt8) {
  EmbertdProcess server = StartServer({"--weights", "int8"});
  auto stub = Connect(server.addresses()[1]);
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(stub->GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.weights(), "int8");
  EXPECT_EQ(info.weight_dtype(), "F32");  // quantised at load from the F32 folder
  EXPECT_EQ(info.parameter_count(), model_->parameter_count());
}

TEST_F(EmbertdTest, ModelInfoNamesTheGemmKernelTheOperatorChose) {
  setenv("EMBERT_GEMM_KERNEL", "generic", 1);
  EmbertdProcess server = StartServer({});
  unsetenv("EMBERT_GEMM_KERNEL");
  auto stub = Connect(server.addresses()[1]);
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(stub->GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.gemm_kernel(), "generic");
}

TEST_F(EmbertdTest, GracefulShutdownFinishesStepsInFlight) {
  // steps wait up to 1 s (the limit) for a batch, and SIGTERM goes out once the
  // server has logged every one of them (debug event=step_received), so it
  // lands while they are queued: on a loaded machine a fixed wait was not
  // always enough for every request to arrive. Their replies must all arrive:
  // closing the connection right after the last one once lost replies the
  // client had not read yet ("Broken pipe"), which rpc::CallGate prevents
  EmbertdProcess server = StartServer({"--max-batch", "64", "--max-queue-delay-us", "1000000"}, "debug");
  auto stub = Connect(server.addresses()[0]);
  std::mt19937_64 rng(9);
  const int n = 4;
  std::vector<std::string> ids;
  for (int i = 0; i < n; ++i) ids.push_back(Create(stub.get(), CreateRequest(i)));
  std::vector<grpc::Status> results(n);
  std::vector<std::thread> threads;
  v1::Panorama p = client::RandomPanorama(Shape(), rng);
  for (int i = 0; i < n; ++i) {
    threads.emplace_back([&, i] {
      v1::StepRequest step;
      step.set_session_id(ids[i]);
      *step.mutable_panorama() = p;
      v1::StepResponse r;
      results[i] = Step(stub.get(), step, &r);
    });
  }
  auto logged = [&](const std::string& event) {
    const std::string log = server.Log();
    int count = 0;
    for (size_t at = log.find(event); at != std::string::npos; at = log.find(event, at + 1)) {
      ++count;
    }
    return count;
  };
  auto await_logged = [&](const std::string& event, int count) {
    for (absl::Time until = absl::Now() + absl::Seconds(10); logged(event) < count && absl::Now() < until;) {
      absl::SleepFor(absl::Milliseconds(5));
    }
    return logged(event);
  };
  ASSERT_EQ(await_logged("event=step_received", n), n) << server.Log();
  server.Signal(SIGTERM);
  ASSERT_EQ(await_logged("event=draining", 1), 1) << server.Log();
  // a call after the gate has closed is turned away, by embertd while the
  // calls drain or by gRPC once it has closed the connections
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
    v1::CreateSessionResponse created;
    grpc::Status late = stub->CreateSession(&ctx, CreateRequest(n), &created);
    EXPECT_EQ(late.error_code(), grpc::StatusCode::UNAVAILABLE) << late.error_message();
  }
  int rc = server.Wait();
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(rc, 0) << server.Log();
  for (int i = 0; i < n; ++i) EXPECT_TRUE(results[i].ok()) << results[i].error_message();
  // every call was answered inside the grace period, and only then were the connections closed
  // (how long that takes is the machine's business: a hang would meet the test's timeout)
  const std::string log = server.Log();
  EXPECT_EQ(logged("all_answered=true"), 1) << log;
  ASSERT_NE(log.find("event=connections_closed"), std::string::npos) << log;
  EXPECT_LT(log.find("all_answered=true"), log.find("event=connections_closed")) << log;
  // nothing listens any more
  v1::StepResponse r;
  v1::StepRequest step;
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Milliseconds(500)));
  EXPECT_FALSE(stub->Step(&ctx, step, &r).ok());
}

// Calls that arrive while embertd shuts down were answered CANCELLED (gRPC 1.51 drops a call
// that reaches it once its own shutdown has begun, and embertd began it the moment the calls
// in flight were answered). Clients calling as fast as they can, on open connections and on
// a fresh one each call, are turned away with UNAVAILABLE ("shutting down", or no server to
// connect to), never CANCELLED: each stops at its first refusal, as a client that goes
// elsewhere does, and gRPC's shutdown begins once they have.
TEST_F(EmbertdTest, CallsDuringShutdownAreUnavailableNeverCancelled) {
  EmbertdProcess server = StartServer({}, "info");
  std::mutex mu;
  std::map<int, int> codes;  // a client's first refusal's code -> clients
  std::map<int, std::string> messages;
  std::atomic<int> ok_calls{0};
  std::vector<std::thread> clients;
  for (int i = 0; i < 8; ++i) {
    clients.emplace_back([&, i] {
      const std::string& address = server.addresses()[i % 2];
      auto stub = Connect(address);
      for (;;) {
        if (i >= 4) stub = Connect(address);  // a fresh connection each call
        grpc::ClientContext ctx;
        ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(10)));
        v1::ServerStats stats;
        grpc::Status s = stub->GetStats(&ctx, {}, &stats);
        if (s.ok()) {
          ++ok_calls;
          continue;
        }
        std::lock_guard<std::mutex> l(mu);
        ++codes[s.error_code()];
        messages[s.error_code()] = s.error_message();
        return;
      }
    });
  }
  absl::SleepFor(absl::Milliseconds(200));
  server.Signal(SIGTERM);
  const int rc = server.Wait();
  for (std::thread& t : clients) t.join();
  EXPECT_EQ(rc, 0) << server.Log();
  EXPECT_GT(ok_calls.load(), 0);
  EXPECT_EQ(codes[grpc::StatusCode::UNAVAILABLE], 8) << server.Log();
  for (const auto& [code, n] : codes) {
    EXPECT_EQ(code, grpc::StatusCode::UNAVAILABLE)
        << n << " clients got code " << code << ": " << messages[code];
  }
  const std::string log = server.Log();
  EXPECT_NE(log.find("event=quiet"), std::string::npos) << log;
  EXPECT_NE(log.find("quiet=true"), std::string::npos) << log;
}

// Calls still unanswered when the shutdown grace runs out are cancelled; the exit code was 0
// all the same. It is 3, and the log says how many.
TEST_F(EmbertdTest, ExitCodeSaysWhenTheGraceRanOutWithCallsUnanswered) {
  // the step waits up to 1 s for a batch; the grace is 0
  EmbertdProcess server = StartServer(
      {"--max-batch", "8", "--max-queue-delay-us", "1000000", "--shutdown-grace-s", "0"}, "debug");
  auto stub = Connect(server.addresses()[0]);
  std::mt19937_64 rng(41);
  v1::StepRequest step;
  step.set_session_id(Create(stub.get(), CreateRequest(0)));
  *step.mutable_panorama() = client::RandomPanorama(Shape(), rng);
  grpc::Status result;
  std::thread call([&] {
    v1::StepResponse r;
    result = Step(stub.get(), step, &r);
  });
  for (absl::Time until = absl::Now() + absl::Seconds(10);
       server.Log().find("event=step_received") == std::string::npos && absl::Now() < until;) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  server.Signal(SIGTERM);
  const int rc = server.Wait();
  call.join();
  const std::string log = server.Log();
  EXPECT_EQ(rc, 3) << log;
  EXPECT_FALSE(result.ok());
  EXPECT_NE(log.find("all_answered=false unanswered=1"), std::string::npos) << log;
  EXPECT_NE(log.find("level=error event=shutdown_done unanswered=1"), std::string::npos) << log;
}

TEST_F(EmbertdTest, SigintShutsDownCleanlyWithAnIdleClientConnected) {
  EmbertdProcess server = StartServer();
  auto stub = Connect(server.addresses()[1]);
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(stub->GetModelInfo(&ctx, {}, &info).ok());
  // gRPC's graceful GOAWAY waits a few seconds for the idle client's ping ack
  absl::Time t0 = absl::Now();
  EXPECT_EQ(server.Stop(SIGINT), 0) << server.Log();
  EXPECT_LT(absl::Now() - t0, absl::Seconds(15));
}

TEST_F(EmbertdTest, BenchClientReportsEveryStep) {
  EmbertdProcess server = StartServer();
  client::BenchServerOptions o;
  o.server = server.addresses()[0];
  o.sessions = 3;
  o.steps = 4;
  absl::StatusOr<client::BenchServerResult> r = client::RunServerBench(o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->steps, 12);
  EXPECT_EQ(r->errors, 0) << r->first_error;
  EXPECT_GT(r->steps_per_s, 0);
  EXPECT_LE(r->p50_ms, r->p95_ms);
  EXPECT_LE(r->p95_ms, r->p99_ms);
  std::string json = client::BenchServerResultToJson(*r);
  for (const char* key : {"\"sessions\"", "\"steps\"", "\"errors\"", "\"steps_per_s\"", "\"p50_ms\"",
                          "\"p95_ms\"", "\"p99_ms\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
}

}  // namespace
}  // namespace embert::server
