// The Simulator service in process: validation, registry limits and expiry,
// episode limits and the expert path, and the gRPC surface over a Unix socket.
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "embert/sim/alfred.h"
#include "embert/v1/sim.grpc.pb.h"
#include "rpc/raw_call.h"
#include "service/episode_registry.h"
#include "service/sim_server.h"
#include "service/task_catalog.h"
#include "service/validate.h"

namespace embert::sim_worker {
namespace {

constexpr const char* kLookAt =
    "valid_seen/look_at_obj_in_light-AlarmClock-None-DeskLamp-323/trial_T20190909_044715_250790";

TEST(Validate, ActionsMapOneToOne) {
  for (int i = 1; i <= sim::kNumActionTypes; ++i) {
    auto a = FromProtoAction(static_cast<v1::Action>(i));
    ASSERT_TRUE(a.has_value());
    EXPECT_EQ(ToProtoAction(*a), static_cast<v1::Action>(i));
  }
  EXPECT_FALSE(FromProtoAction(v1::ACTION_UNSPECIFIED).has_value());
  EXPECT_EQ(*FromProtoAction(v1::ACTION_STOP), sim::ActionType::kStop);
  EXPECT_EQ(*FromProtoAction(v1::ACTION_PICKUP_OBJECT), sim::ActionType::kPickupObject);
}

TEST(Validate, ActNamesTheField) {
  v1::ActRequest r;
  r.set_action(v1::ACTION_MOVE_AHEAD);
  EXPECT_NE(ValidateAct(r, 300, 300).status().message().find("episode_id"), std::string::npos);
  r.set_episode_id(std::string(100, 'a'));
  EXPECT_NE(ValidateAct(r, 300, 300).status().message().find("limit is 64"), std::string::npos);
  r.set_episode_id("abc");
  r.set_action(v1::ACTION_UNSPECIFIED);
  auto s = ValidateAct(r, 300, 300).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("action = 0"), std::string::npos) << s;
  r.set_action(v1::ACTION_PICKUP_OBJECT);
  r.mutable_mask()->add_rle(89999);
  r.mutable_mask()->add_rle(5);  // runs past the 300x300 frame
  s = ValidateAct(r, 300, 300).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("mask.rle"), std::string::npos) << s;
  r.mutable_mask()->set_rle(1, 1);
  auto ok = ValidateAct(r, 300, 300);
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ(ok->mask->Count(), 1);
  r.mutable_mask()->add_rle(3);  // odd count
  EXPECT_FALSE(ValidateAct(r, 300, 300).ok());
}

TEST(Validate, CreateEpisodeLimits) {
  v1::CreateEpisodeRequest r;
  EXPECT_NE(ValidateCreateEpisode(r, 600).message().find("task is not set"), std::string::npos);
  r.mutable_task()->set_alfred(kLookAt);
  EXPECT_TRUE(ValidateCreateEpisode(r, 600).ok());
  r.mutable_options()->set_max_steps(1001);
  EXPECT_NE(ValidateCreateEpisode(r, 600).message().find("options.max_steps = 1001"), std::string::npos);
  r.mutable_options()->set_max_steps(0);
  r.mutable_options()->set_idle_timeout_s(601);
  EXPECT_NE(ValidateCreateEpisode(r, 600).message().find("options.idle_timeout_s"), std::string::npos);
}

TEST(TaskRef, RefusesEscapes) {
  EXPECT_TRUE(ValidateTaskRef("valid_seen/a/b", "task.alfred").ok());
  for (const std::string& bad :
       std::vector<std::string>{"valid_seen/a", "valid_seen/../b", "/a/b/c", "a//b", "a/b/c/d", "a/b\\c/d",
                                std::string("a/b\0/c", 6), "a/b\n/c"}) {
    auto s = ValidateTaskRef(bad, "task.alfred");
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(s.message().find("task.alfred"), std::string::npos);
  }
}

// errors show at most 64 bytes of a request's string, escaped, and its length when cut
TEST(TaskRef, ErrorsNeverEchoLongOrNulLadenValues) {
  std::string big(1 << 20, 'a');
  big[10] = '\0';
  auto s = ValidateTaskRef(big, "task.alfred");
  EXPECT_NE(s.message().find("task.alfred = \"aaaaaaaaaa\\x00aaa"), std::string::npos) << s;
  EXPECT_NE(s.message().find("...\" (1048576 bytes) is not"), std::string::npos) << s;
  EXPECT_LT(s.message().size(), 250u);
  TaskCatalog catalog(EMBERT_ALFRED_DIR);
  int total = 0;
  auto listed = catalog.List(std::string("valid\0seen", 10), "", 0, 0, &total);
  EXPECT_EQ(listed.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(listed.status().message().find("split = \"valid\\x00seen\" is not a split folder name"),
            std::string::npos)
      << listed.status();
  auto generated = catalog.LoadGenerated(std::string(100000, 's'), 0, "", 0);
  EXPECT_NE(generated.status().message().find("(100000 bytes) is not train"), std::string::npos)
      << generated.status();
  EXPECT_LT(generated.status().message().size(), 250u);
  EpisodeRegistry registry(1);
  auto gone = registry.Acquire(std::string(64, '\x01'), "");
  EXPECT_NE(gone.status().message().find("episode_id \"\\x01\\x01"), std::string::npos) << gone.status();
}

TEST(TaskCatalog, ListsAndLoadsAlfred) {
  TaskCatalog catalog(EMBERT_ALFRED_DIR);
  int total = 0;
  auto all = catalog.List("valid_seen", "", 0, 0, &total);
  ASSERT_TRUE(all.ok()) << all.status();
  EXPECT_EQ(total, static_cast<int>(all->size()));
  EXPECT_GT(total, 200);
  EXPECT_TRUE(
      std::is_sorted(all->begin(), all->end(), [](const auto& a, const auto& b) { return a.ref < b.ref; }));
  auto page = catalog.List("valid_seen", "pick_heat_then_place_in_recep", 2, 3, &total);
  ASSERT_TRUE(page.ok());
  EXPECT_EQ(page->size(), 3u);
  for (const auto& t : *page) EXPECT_EQ(t.task_type, "pick_heat_then_place_in_recep");
  EXPECT_EQ(catalog.List("no_such_split", "", 0, 0, &total).status().code(), absl::StatusCode::kNotFound);

  auto ep = catalog.Load(kLookAt, 1);
  ASSERT_TRUE(ep.ok()) << ep.status();
  auto ep0 = catalog.Load(kLookAt, 0);
  ASSERT_TRUE(ep0.ok());
  EXPECT_NE(ep->goal, ep0->goal);  // annotation 1 has its own language
  EXPECT_EQ(ep->expert.size(), ep0->expert.size());
  EXPECT_EQ(catalog.Load(kLookAt, 99).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(catalog.Load("valid_seen/nope/trial", 0).status().code(), absl::StatusCode::kNotFound);
}

// offsets and annotations are uint32 on the wire: the largest ones page past the end or are
// refused by their unsigned value, never read as negative indexes
TEST(TaskCatalog, LargeOffsetsAndAnnotationsStayUnsigned) {
  TaskCatalog catalog(EMBERT_ALFRED_DIR);
  int total = 0;
  auto all = catalog.List("valid_seen", "", 0, 0, &total);
  ASSERT_TRUE(all.ok()) << all.status();
  const int n = total;
  for (uint32_t offset : {static_cast<uint32_t>(n), 1u << 31, 4294967295u}) {
    for (uint32_t limit : {0u, 5u, 10000u}) {
      auto page = catalog.List("valid_seen", "", offset, limit, &total);
      ASSERT_TRUE(page.ok()) << page.status();
      EXPECT_TRUE(page->empty()) << offset << " " << limit;
      EXPECT_EQ(total, n);
    }
  }
  auto last = catalog.List("valid_seen", "", static_cast<uint32_t>(n - 1), 10000, &total);
  ASSERT_TRUE(last.ok());
  ASSERT_EQ(last->size(), 1u);
  EXPECT_EQ(last->front().ref, all->back().ref);
  auto bad = catalog.Load(kLookAt, 4294967295u);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("annotation = 4294967295 is outside [0, 3)"), std::string::npos)
      << bad.status();
  auto generated = catalog.LoadGenerated("valid_seen", 1, "", 4294967295u);
  EXPECT_NE(generated.status().message().find("annotation = 4294967295 is outside"), std::string::npos)
      << generated.status();
}

TEST(Validate, ListTasksLimitsOffsetsAndSeeds) {
  v1::ListTasksRequest r;
  r.set_split("valid_seen");
  r.set_offset(4294967295u);
  r.set_limit(10000);
  EXPECT_TRUE(ValidateListTasks(r).ok());
  r.set_limit(10001);
  EXPECT_NE(ValidateListTasks(r).message().find("limit = 10001 is above 10000"), std::string::npos);
  r.set_split("generated/valid_seen");
  r.set_offset(0);
  r.set_limit(1000);
  EXPECT_TRUE(ValidateListTasks(r).ok());
  r.set_limit(1001);  // was silently listed as 1000
  auto s = ValidateListTasks(r);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("limit = 1001 is above 1000"), std::string::npos) << s;
  r.set_limit(4294967295u);
  EXPECT_NE(ValidateListTasks(r).message().find("limit = 4294967295 is above 1000"), std::string::npos);
  r.set_limit(0);
  r.set_offset(3);
  EXPECT_NE(ValidateListTasks(r).message().find("offset = 3 must be 0"), std::string::npos);
  r.set_offset(0);
  r.set_seed(18446744073709551615u - 19);  // the 20 default tasks end at the largest seed
  EXPECT_TRUE(ValidateListTasks(r).ok());
  r.set_seed(18446744073709551615u - 18);
  EXPECT_NE(ValidateListTasks(r).message().find("seed = 18446744073709551597 with 20 tasks passes"),
            std::string::npos)
      << ValidateListTasks(r);
}

TEST(EpisodeRegistry, CapacityExpiryAndNotFound) {
  absl::Time now = absl::Now();
  EpisodeRegistry registry(2, 0, [&now] { return now; });
  TaskCatalog catalog(EMBERT_ALFRED_DIR);
  auto make = [&]() {
    auto task = catalog.Load(kLookAt, 0);
    return std::move(*Episode::Create(std::move(*task), {}));
  };
  ASSERT_TRUE(registry.Reserve("").ok());
  auto a = registry.Add("", make(), absl::Seconds(10), false).value();
  ASSERT_TRUE(registry.Reserve("").ok());
  auto b = registry.Add("", make(), absl::Seconds(100), false).value();
  auto full = registry.Reserve("");
  EXPECT_EQ(full.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(full.message().find("max_episodes = 2"), std::string::npos);
  EXPECT_EQ(a->id.size(), 32u);
  EXPECT_NE(a->id, b->id);

  // a busy episode never expires; an idle one does, and says so afterwards
  auto held = registry.Acquire(a->id, "");
  ASSERT_TRUE(held.ok());
  now += absl::Seconds(11);
  EXPECT_TRUE(registry.ExpireIdle().empty());
  registry.Release(**held);
  now += absl::Seconds(11);
  auto expired = registry.ExpireIdle();
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0], a->id);
  auto gone = registry.Acquire(a->id, "");
  EXPECT_EQ(gone.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(gone.status().message().find("expired"), std::string::npos);
  EXPECT_EQ(registry.Acquire("0123", "").status().code(), absl::StatusCode::kNotFound);
  // an id that is open already is refused, and the reservation stays for the caller to give back
  ASSERT_TRUE(registry.Reserve("").ok());
  auto taken = registry.Add("", make(), absl::Seconds(100), false, b->id);
  EXPECT_EQ(taken.status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(registry.Reserve("").code(), absl::StatusCode::kResourceExhausted);
  registry.Unreserve("");
  EXPECT_TRUE(registry.Remove(b->id, "").ok());
  EXPECT_EQ(registry.size(), 0);
}

TEST(Episode, LimitsEndReasonsAndExpertPath) {
  TaskCatalog catalog(EMBERT_ALFRED_DIR);
  auto task = catalog.Load(kLookAt, 0);
  ASSERT_TRUE(task.ok());
  auto ep = Episode::Create(*task, {3, 10});
  ASSERT_TRUE(ep.ok()) << ep.status();
  Episode& e = **ep;
  auto next = e.ExpertAction();
  ASSERT_TRUE(next.ok()) << next.status();
  EXPECT_TRUE(next->on_plan);
  EXPECT_EQ(next->step.type, task->expert[0].type);
  // the expert's first step, then a step off the plan: the expert answers with the way back
  ASSERT_TRUE(e.Act(next->step.type, next->step.target_id, nullptr).ok());
  auto second = e.ExpertAction();
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(second->plan_index, 1);
  EXPECT_TRUE(second->on_plan);
  const int horizon = e.world().agent().horizon;
  auto off = e.Act(sim::ActionType::kLookUp, "", nullptr);
  ASSERT_TRUE(off.ok());
  ASSERT_TRUE(off->result.success);
  ASSERT_NE(e.world().agent().horizon, horizon);
  auto back = e.ExpertAction();
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_FALSE(back->on_plan);
  EXPECT_EQ(back->plan_index, 1);
  EXPECT_TRUE(sim::IsNavigation(back->step.type));
  auto last = e.Act(sim::ActionType::kRotateLeft, "", nullptr);
  ASSERT_TRUE(last.ok());
  EXPECT_TRUE(last->done);
  EXPECT_EQ(last->end_reason, EndReason::kMaxSteps);
  EXPECT_EQ(e.steps(), 3);
  EXPECT_EQ(e.Act(sim::ActionType::kStop, "", nullptr).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(e.Metrics().path_length, 3);

  // ten failures end an episode; Stop is not a step
  auto ep2 = Episode::Create(*task, {1000, 10});
  ASSERT_TRUE(ep2.ok());
  StepOutcome o;
  for (int i = 0; i < 10; ++i) {
    auto r = (*ep2)->Act(sim::ActionType::kPutObject, "", nullptr);  // empty hand
    ASSERT_TRUE(r.ok());
    EXPECT_FALSE(r->result.success);
    o = *r;
  }
  EXPECT_EQ(o.end_reason, EndReason::kMaxFailures);
  auto ep3 = Episode::Create(*task, {});
  auto stop = (*ep3)->Act(sim::ActionType::kStop, "", nullptr);
  ASSERT_TRUE(stop.ok());
  EXPECT_EQ(stop->end_reason, EndReason::kStop);
  EXPECT_EQ((*ep3)->steps(), 0);
  EXPECT_EQ((*ep3)->Act(sim::ActionType::kPickupObject, "NoSuch|1|2|3", nullptr).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

// the real server on a Unix socket
class SimServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> n{0};
    sock_ = absl::StrCat("/tmp/embert_worker_test_", getpid(), "_", n++, ".sock");
    SimServerConfig config;
    config.listen = {"unix:" + sock_};
    config.render_threads = 2;
    config.renderer.platform = sim::render::EglPlatform::kSurfaceless;
    config.service.alfred_root = EMBERT_ALFRED_DIR;
    config.service.max_episodes = 2;
    config.service.idle_timeout_s = 1;
    auto server = SimServer::Start(config);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::move(*server);
    channel_ = grpc::CreateChannel("unix:" + sock_, grpc::InsecureChannelCredentials());
    stub_ = v1::Simulator::NewStub(channel_);
  }
  void TearDown() override {
    if (server_) server_->Shutdown(absl::Seconds(1));
    std::filesystem::remove(sock_);
  }
  grpc::Status Create(v1::CreateEpisodeResponse* out, const std::string& task = kLookAt) {
    grpc::ClientContext ctx;
    v1::CreateEpisodeRequest r;
    r.mutable_task()->set_alfred(task);
    r.mutable_options()->set_include_labels(true);
    return stub_->CreateEpisode(&ctx, r, out);
  }

  // Carries out `action` (with `mask` for an interaction); *done and *success from the reply.
  void Act(const std::string& episode, v1::Action action, const v1::Mask& mask, bool* done, bool* success) {
    grpc::ClientContext ctx;
    v1::ActRequest act;
    act.set_episode_id(episode);
    act.set_action(action);
    *act.mutable_mask() = mask;
    v1::ActResponse out;
    ASSERT_TRUE(stub_->Act(&ctx, act, &out).ok());
    *done = out.done();
    *success = out.metrics().success();
  }

  // Follows GetExpertAction through masks until the episode ends (at most `limit` steps);
  // *off: how many answers were steps back to the plan.
  void FollowExpert(const std::string& episode, int limit, bool* done, bool* success, int* off) {
    *done = *success = false;
    *off = 0;
    for (int i = 0; i < limit && !*done; ++i) {
      grpc::ClientContext ce;
      v1::GetExpertActionRequest er;
      er.set_episode_id(episode);
      v1::GetExpertActionResponse next;
      grpc::Status s = stub_->GetExpertAction(&ce, er, &next);
      ASSERT_TRUE(s.ok()) << s.error_message();
      *off += next.on_plan() ? 0 : 1;
      Act(episode, next.action(), next.mask(), done, success);
    }
  }

  std::string sock_;
  std::unique_ptr<SimServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Simulator::Stub> stub_;
};

TEST_F(SimServerTest, EpisodeOverGrpc) {
  v1::CreateEpisodeResponse ep;
  ASSERT_TRUE(Create(&ep).ok());
  EXPECT_EQ(ep.episode_id().size(), 32u);
  EXPECT_FALSE(ep.goal().empty());
  EXPECT_GT(ep.instructions_size(), 0);
  EXPECT_EQ(ep.task_type(), "look_at_obj_in_light");
  EXPECT_EQ(ep.max_steps(), 1000u);
  const v1::Panorama& p = ep.observation().panorama();
  ASSERT_EQ(p.views_size(), 4);
  EXPECT_LE(p.views(0).detections_size(), 36);
  for (int v = 1; v < 4; ++v) EXPECT_LE(p.views(v).detections_size(), 18);
  ASSERT_GT(p.views(0).detections_size(), 0);
  const v1::Detection& d = p.views(0).detections(0);
  EXPECT_EQ(d.features_size(), 256);
  EXPECT_FALSE(d.label().object_class().empty());
  EXPECT_GE(d.box().x2(), d.box().x1());
  EXPECT_LE(d.box().x2(), 300.0f);
  EXPECT_GT(d.mask().rle_size(), 0);

  // act on the front detection's mask: the simulator resolves the same object
  grpc::ClientContext c1;
  v1::ActRequest act;
  act.set_episode_id(ep.episode_id());
  act.set_action(v1::ACTION_OPEN_OBJECT);
  *act.mutable_mask() = d.mask();
  v1::ActResponse out;
  ASSERT_TRUE(stub_->Act(&c1, act, &out).ok());
  EXPECT_EQ(out.target_object_id(), d.label().object_id());
  EXPECT_DOUBLE_EQ(out.target_iou(), 1.0);
  EXPECT_EQ(out.observation().step(), 1u);

  // an interaction the plan does not make at step 0: once it changed the world the expert has no
  // answer and says why; while it failed the expert answers
  grpc::ClientContext c2;
  v1::GetExpertActionRequest er;
  er.set_episode_id(ep.episode_id());
  v1::GetExpertActionResponse eo;
  grpc::Status es = stub_->GetExpertAction(&c2, er, &eo);
  if (out.result().failure_reason() == v1::FAILURE_REASON_UNSPECIFIED) {
    EXPECT_EQ(es.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_NE(es.error_message().find("OpenObject on \"" + d.label().object_id() + "\""), std::string::npos)
        << es.error_message();
  } else {
    EXPECT_TRUE(es.ok()) << es.error_message();
  }

  // frames on request
  grpc::ClientContext c3;
  v1::GetObservationRequest gr;
  gr.set_episode_id(ep.episode_id());
  gr.set_include_frames(true);
  v1::Observation obs;
  ASSERT_TRUE(stub_->GetObservation(&c3, gr, &obs).ok());
  EXPECT_EQ(obs.panorama().views(0).png().substr(1, 3), "PNG");
  EXPECT_EQ(obs.top_down_png().substr(1, 3), "PNG");

  // a Put with nothing in hand fails; the result carries the reason for the agent's recovery
  grpc::ClientContext c_put;
  act.set_action(v1::ACTION_PUT_OBJECT);
  ASSERT_TRUE(stub_->Act(&c_put, act, &out).ok());
  EXPECT_FALSE(out.result().success());
  EXPECT_EQ(out.result().failure_reason(), v1::FAILURE_REASON_HAND_EMPTY);

  grpc::ClientContext c4;
  v1::CloseEpisodeRequest cr;
  cr.set_episode_id(ep.episode_id());
  v1::CloseEpisodeResponse co;
  ASSERT_TRUE(stub_->CloseEpisode(&c4, cr, &co).ok());
  EXPECT_EQ(co.steps(), 2u);  // the Open and the failed Put
  grpc::ClientContext c5;
  EXPECT_EQ(stub_->Act(&c5, act, &out).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(SimServerTest, ErrorsCapacityAndExpiry) {
  v1::CreateEpisodeResponse e1, e2, e3;
  ASSERT_TRUE(Create(&e1).ok());
  ASSERT_TRUE(Create(&e2).ok());
  grpc::Status full = Create(&e3);
  EXPECT_EQ(full.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(full.error_message().find("max_episodes"), std::string::npos);
  EXPECT_EQ(Create(&e3, "valid_seen/nope/trial_x").error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Create(&e3, "../../etc").error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  grpc::ClientContext c1;
  v1::ActRequest act;
  act.set_episode_id(e1.episode_id());
  act.set_action(static_cast<v1::Action>(42));
  v1::ActResponse out;
  grpc::Status bad = stub_->Act(&c1, act, &out);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("action = 42"), std::string::npos);

  // idle episodes (1 s here) are dropped by the reaper
  absl::SleepFor(absl::Milliseconds(1600));
  grpc::ClientContext c2;
  act.set_action(v1::ACTION_MOVE_AHEAD);
  grpc::Status expired = stub_->Act(&c2, act, &out);
  EXPECT_EQ(expired.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(expired.error_message().find("expired"), std::string::npos) << expired.error_message();
  EXPECT_EQ(server_->service().registry().size(), 0);
  EXPECT_TRUE(Create(&e3).ok());
}

// ListTasks with offset >= 2^31 once killed embert-sim (the offset was cast to int), and just
// below that built its response from memory outside the task list; CreateEpisode said
// "annotation = -1" for 4294967295
TEST_F(SimServerTest, LargeOffsetsAndAnnotationsOverGrpc) {
  v1::ListTasksRequest lr;
  lr.set_split("valid_seen");
  v1::ListTasksResponse all;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub_->ListTasks(&ctx, lr, &all).ok());
  }
  ASSERT_GT(all.total(), 0u);
  for (uint32_t offset : {all.total(), 1u << 31, (1u << 31) + 1, 4294967295u}) {
    for (uint32_t limit : {0u, 1u, 10000u}) {
      grpc::ClientContext ctx;
      lr.set_offset(offset);
      lr.set_limit(limit);
      v1::ListTasksResponse page;
      grpc::Status s = stub_->ListTasks(&ctx, lr, &page);
      ASSERT_TRUE(s.ok()) << offset << ": " << s.error_message();
      EXPECT_EQ(page.tasks_size(), 0) << offset;
      EXPECT_EQ(page.total(), all.total());
    }
  }
  grpc::ClientContext ctx;
  v1::CreateEpisodeRequest cr;
  cr.mutable_task()->set_alfred(kLookAt);
  cr.set_annotation(4294967295u);
  v1::CreateEpisodeResponse ep;
  grpc::Status s = stub_->CreateEpisode(&ctx, cr, &ep);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("annotation = 4294967295 is outside [0, 3)"), std::string::npos)
      << s.error_message();
}

// A gzip-compressed request was inflated whole before any size check (gRPC 1.51 applies the
// receive limit after inflating): 128 KB on the wire held 128 MB. Compressed requests are
// refused before they are inflated. The request bytes are built before measuring.
TEST_F(SimServerTest, CompressedRequestsAreRefusedBeforeTheyAreInflated) {
  auto channel = embert::testing::UnlimitedChannel("unix:" + sock_);
  v1::ListTasksRequest small;
  small.set_split("valid_seen");
  small.set_limit(1);
  v1::ListTasksRequest bomb = small;
  bomb.set_task_type(std::string(128 << 20, 'a'));  // deflates to about 128 KB
  const grpc::ByteBuffer small_bytes = embert::testing::BytesToBuffer(small.SerializeAsString());
  const grpc::ByteBuffer bomb_bytes = embert::testing::BytesToBuffer(bomb.SerializeAsString());
  bomb.Clear();
  ASSERT_TRUE(embert::testing::RawUnaryCall(channel, "/embert.v1.Simulator/ListTasks", small_bytes).ok());
  ASSERT_TRUE(embert::testing::ResetPeakResident());
  const int64_t before = embert::testing::PeakResidentBytes();
  for (const grpc::ByteBuffer* request : {&bomb_bytes, &small_bytes}) {
    grpc::Status s = embert::testing::RawUnaryCall(channel, "/embert.v1.Simulator/ListTasks", *request,
                                                   GRPC_COMPRESS_GZIP);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNIMPLEMENTED) << s.error_message();
    EXPECT_NE(s.error_message().find("'gzip' is disabled"), std::string::npos) << s.error_message();
  }
  const int64_t grown = embert::testing::PeakResidentBytes() - before;
  EXPECT_LT(grown, 32 << 20) << "peak memory grew by " << grown / (1 << 20) << " MB";
  EXPECT_TRUE(embert::testing::RawUnaryCall(channel, "/embert.v1.Simulator/ListTasks", small_bytes).ok());
}

// A second server on the same Unix socket path once took it over and deleted it when it
// stopped, leaving the first unreachable there. It refuses to start; the first keeps serving.
TEST_F(SimServerTest, ASecondServerOnTheSameSocketRefusesToStart) {
  SimServerConfig config;
  config.listen = {"unix:" + sock_};
  config.render_threads = 1;
  config.renderer.platform = sim::render::EglPlatform::kSurfaceless;
  config.service.alfred_root = EMBERT_ALFRED_DIR;
  auto second = SimServer::Start(config);
  ASSERT_FALSE(second.ok()) << "the socket was taken over";
  EXPECT_NE(second.status().message().find("another server is listening on that socket"), std::string::npos)
      << second.status();
  EXPECT_NE(second.status().message().find(sock_), std::string::npos) << second.status();
  EXPECT_TRUE(std::filesystem::exists(sock_));
  grpc::ClientContext ctx;
  v1::ListTasksRequest lr;
  lr.set_split("valid_seen");
  lr.set_limit(1);
  v1::ListTasksResponse listed;
  grpc::Status s = stub_->ListTasks(&ctx, lr, &listed);
  EXPECT_TRUE(s.ok()) << s.error_message();
}

// An Act whose deadline passes while it waits for a render thread is dropped unapplied,
// so that the client's retry moves the agent once (it was applied, then applied again).
TEST_F(SimServerTest, AnActWhoseDeadlinePassedInTheQueueIsNotApplied) {
  v1::CreateEpisodeResponse ep;
  ASSERT_TRUE(Create(&ep).ok());
  // keep both render threads busy with observations that draw and encode frames, each observer
  // asking again until the abandoned Act is counted: a one-shot burst can drain before the queue
  // is full on a loaded machine, and the episode's 1 s idle timeout then ends it (each call
  // renews it)
  constexpr int kObservers = 12;
  std::vector<std::thread> busy;
  busy.reserve(kObservers);
  std::atomic<bool> act_counted{false};
  std::atomic<int> failed{0};
  for (int i = 0; i < kObservers; ++i) {
    busy.emplace_back([&] {
      while (!act_counted.load()) {
        grpc::ClientContext ctx;
        v1::GetObservationRequest r;
        r.set_episode_id(ep.episode_id());
        r.set_include_frames(true);
        v1::Observation o;
        if (!stub_->GetObservation(&ctx, r, &o).ok()) failed++;
      }
    });
  }
  for (absl::Time until = absl::Now() + absl::Seconds(10);
       server_->service().calls().in_flight() < kObservers - 2 && absl::Now() < until;) {
    absl::SleepFor(absl::Microseconds(200));
  }
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(absl::Now() + absl::Milliseconds(20)));
  v1::ActRequest act;
  act.set_episode_id(ep.episode_id());
  act.set_action(v1::ACTION_ROTATE_LEFT);
  v1::ActResponse out;
  EXPECT_EQ(stub_->Act(&ctx, act, &out).error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  // the abandoned Act is counted when a render thread reaches it in the queue
  for (absl::Time until = absl::Now() + absl::Seconds(10);
       server_->service().stats().calls_abandoned.load() == 0 && absl::Now() < until;) {
    absl::SleepFor(absl::Milliseconds(1));
  }
  act_counted = true;
  for (std::thread& t : busy) t.join();
  EXPECT_EQ(failed.load(), 0);
  EXPECT_EQ(server_->service().stats().calls_abandoned.load(), 1u);
  grpc::ClientContext oc;
  v1::GetObservationRequest r;
  r.set_episode_id(ep.episode_id());
  v1::Observation o;
  ASSERT_TRUE(stub_->GetObservation(&oc, r, &o).ok());
  EXPECT_EQ(o.step(), 0u) << "the expired Act moved the agent";
}

// A shutdown whose grace runs out with calls unanswered says how many (embert-sim serve exits
// 3 then; it exited 0).
TEST_F(SimServerTest, ShutdownCountsTheCallsTheGraceLeftUnanswered) {
  grpc::Status created;
  std::thread call([&] {
    v1::CreateEpisodeResponse ep;
    created = Create(&ep);
  });
  for (absl::Time until = absl::Now() + absl::Seconds(10);
       server_->service().calls().in_flight() == 0 && absl::Now() < until;) {
    absl::SleepFor(absl::Microseconds(200));
  }
  ASSERT_EQ(server_->service().calls().in_flight(), 1);
  EXPECT_EQ(server_->Shutdown(absl::ZeroDuration()), 1);
  call.join();
  EXPECT_FALSE(created.ok());
  EXPECT_EQ(server_->Shutdown(absl::Seconds(1)), 0);  // idempotent
}

// Bytes that do not parse as the request message got UNIMPLEMENTED with an empty message;
// they are INVALID_ARGUMENT naming the message and the reason, on gRPC's threads and on
// the render threads' methods alike.
TEST_F(SimServerTest, RequestsThatDoNotParseAreInvalidArgumentWithAMessage) {
  auto channel = embert::testing::UnlimitedChannel("unix:" + sock_);
  for (const char* method : {"/embert.v1.Simulator/ListTasks", "/embert.v1.Simulator/CreateEpisode",
                             "/embert.v1.Simulator/Act", "/embert.v1.Simulator/GetObservation",
                             "/embert.v1.Simulator/CloseEpisode", "/embert.v1.Simulator/GetExpertAction"}) {
    grpc::Status s =
        embert::testing::RawUnaryCall(channel, method, embert::testing::BytesToBuffer("\xff\xff"));
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << method << ": " << s.error_message();
    EXPECT_NE(s.error_message().find("the request (2 bytes) does not parse as embert.v1."), std::string::npos)
        << s.error_message();
  }
  // split, not UTF-8
  grpc::Status s = embert::testing::RawUnaryCall(channel, "/embert.v1.Simulator/ListTasks",
                                                 embert::testing::BytesToBuffer("\x0a\x01\xfe"));
  EXPECT_NE(s.error_message().find("String field 'embert.v1.ListTasksRequest.split' contains invalid UTF-8"),
            std::string::npos)
      << s.error_message();
  EXPECT_EQ(server_->service().stats().invalid_requests.load(), 7u);
}

// procedural tasks through the same RPCs: listed, built, and solved by the expert through masks
TEST_F(SimServerTest, GeneratedTasks) {
  grpc::ClientContext c0;
  v1::ListTasksRequest lr;
  lr.set_split("generated/valid_seen");
  lr.set_seed(7);
  lr.set_limit(2);
  v1::ListTasksResponse listed;
  ASSERT_TRUE(stub_->ListTasks(&c0, lr, &listed).ok());
  ASSERT_EQ(listed.tasks_size(), 2);
  EXPECT_EQ(listed.tasks(1).ref().generated().seed(), 8u);
  EXPECT_FALSE(listed.tasks(0).goal().empty());

  grpc::ClientContext c1;
  v1::CreateEpisodeRequest cr;
  *cr.mutable_task() = listed.tasks(0).ref();
  v1::CreateEpisodeResponse ep;
  ASSERT_TRUE(stub_->CreateEpisode(&c1, cr, &ep).ok());
  EXPECT_EQ(ep.task_type(), listed.tasks(0).task_type());
  bool done = false, success = false;
  int off = 0;
  FollowExpert(ep.episode_id(), 400, &done, &success, &off);
  EXPECT_TRUE(done);
  EXPECT_TRUE(success);
  EXPECT_EQ(off, 0);

  grpc::ClientContext c2;
  cr.mutable_task()->mutable_generated()->set_split("nowhere");
  grpc::Status bad = stub_->CreateEpisode(&c2, cr, &ep);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("task.generated.split"), std::string::npos);
}

// the development split by name (sim::kDevSplit): every 31st train trajectory, listed under its
// train ref, which CreateEpisode takes; a "dev/..." ref is refused by name
TEST_F(SimServerTest, DevelopmentSplitIsListedUnderTrainRefs) {
  grpc::ClientContext c0;
  v1::ListTasksRequest lr;
  lr.set_split("dev");
  v1::ListTasksResponse listed;
  grpc::Status ls = stub_->ListTasks(&c0, lr, &listed);
  ASSERT_TRUE(ls.ok()) << ls.error_message();
  ASSERT_EQ(listed.total(), 213u);
  ASSERT_EQ(listed.tasks_size(), 213);
  auto train = sim::AlfredSource::Create(EMBERT_ALFRED_DIR, "train");
  ASSERT_TRUE(train.ok()) << train.status();
  const std::string under = std::string(EMBERT_ALFRED_DIR) + "/json_2.1.0/";
  for (int k = 0; k < listed.tasks_size(); ++k) {
    ASSERT_EQ(listed.tasks(k).ref().alfred() + "/traj_data.json",
              (*train)->path(31 * k).substr(under.size()));
  }
  EXPECT_EQ(listed.tasks(0).ref().alfred(),
            "train/look_at_obj_in_light-AlarmClock-None-DeskLamp-301/trial_T20190907_174127_043461");
  EXPECT_EQ(listed.tasks(0).task_type(), "look_at_obj_in_light");
  EXPECT_EQ(listed.tasks(212).task_type(), "pick_two_obj_and_place");

  v1::CreateEpisodeResponse ep;
  ASSERT_TRUE(Create(&ep, listed.tasks(1).ref().alfred()).ok());
  EXPECT_EQ(ep.task_type(), "look_at_obj_in_light");
  const std::string dev_ref = "dev" + listed.tasks(1).ref().alfred().substr(5);
  grpc::Status bad = Create(&ep, dev_ref);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(
      bad.error_message().find("dev is a cut of train, not a folder; its tasks are train/<task>/<trial>"),
      std::string::npos)
      << bad.error_message();
}

// x-embert-session against the episode id, and CreateEpisode with the id the client proposes:
// taken, a retry answered as the first until the first Act, another request refused
TEST_F(SimServerTest, SessionKeyAndProposedEpisodeIds) {
  const std::string id = "00112233445566778899aabbccddeeff";
  auto call = [&](auto method, const auto& request, auto* response, const std::string& key) {
    grpc::ClientContext ctx;
    if (!key.empty()) ctx.AddMetadata("x-embert-session", key);
    return (stub_.get()->*method)(&ctx, request, response);
  };
  v1::CreateEpisodeRequest cr;
  cr.mutable_task()->mutable_generated()->set_split("valid_seen");
  cr.mutable_task()->mutable_generated()->set_seed(3);
  cr.set_episode_id(id);
  v1::CreateEpisodeResponse first, again;
  ASSERT_TRUE(call(&v1::Simulator::Stub::CreateEpisode, cr, &first, id).ok());
  EXPECT_EQ(first.episode_id(), id);
  ASSERT_TRUE(call(&v1::Simulator::Stub::CreateEpisode, cr, &again, id).ok());
  EXPECT_EQ(again.SerializeAsString(), first.SerializeAsString());
  v1::CreateEpisodeRequest other = cr;
  other.set_include_frames(true);
  grpc::Status s = call(&v1::Simulator::Stub::CreateEpisode, other, &again, id);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::ALREADY_EXISTS) << s.error_message();
  // the key must be the body's
  v1::ActRequest act;
  act.set_episode_id(id);
  act.set_action(v1::ACTION_ROTATE_LEFT);
  act.set_step(0);
  v1::ActResponse acted;
  s = call(&v1::Simulator::Stub::Act, act, &acted, "ffffffffffffffffffffffffffffffff");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message(),
            absl::StrCat("x-embert-session = \"ffffffffffffffffffffffffffffffff\" but episode_id = \"", id,
                         "\"; they must be equal (docs/api.md, \"Session key\")"));
  ASSERT_TRUE(call(&v1::Simulator::Stub::Act, act, &acted, id).ok());
  // after an Act the episode has moved on: the same request is no retry any more
  s = call(&v1::Simulator::Stub::CreateEpisode, cr, &again, id);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  cr.set_episode_id("not-hex");
  s = call(&v1::Simulator::Stub::CreateEpisode, cr, &again, "");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message(), "episode_id = \"not-hex\" is not 32 lower-case hex digits");
}

// Turned away from the plan's start and walked off, the agent gets the way back from
// GetExpertAction, and following it to the end meets the goal.
TEST_F(SimServerTest, ExpertLeadsBackOntoItsPlan) {
  v1::CreateEpisodeResponse ep;
  ASSERT_TRUE(Create(&ep).ok());
  bool done = false, success = false;
  for (v1::Action a : {v1::ACTION_ROTATE_LEFT, v1::ACTION_MOVE_AHEAD, v1::ACTION_ROTATE_LEFT,
                       v1::ACTION_MOVE_AHEAD, v1::ACTION_LOOK_UP}) {
    Act(ep.episode_id(), a, v1::Mask(), &done, &success);
  }
  int off = 0;
  FollowExpert(ep.episode_id(), 300, &done, &success, &off);
  EXPECT_TRUE(done);
  EXPECT_TRUE(success);
  EXPECT_GE(off, 2);  // at least the LookDown and one turn back
}

}  // namespace
}  // namespace embert::sim_worker
