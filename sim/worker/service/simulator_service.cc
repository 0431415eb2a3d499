#include "service/simulator_service.h"

#include <algorithm>
#include <functional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"
#include "embert/sim/render/render_scene.h"
#include "google/protobuf/util/message_differencer.h"
#include "service/observation.h"
#include "service/validate.h"
#include "spdlog/spdlog.h"

// common.proto's FailureReason carries the simulator's numbers
static_assert(static_cast<int>(embert::sim::FailureReason::kBlocked) == embert::v1::FAILURE_REASON_BLOCKED);
static_assert(static_cast<int>(embert::sim::FailureReason::kNoKnife) == embert::v1::FAILURE_REASON_NO_KNIFE);
static_assert(static_cast<int>(embert::sim::FailureReason::kEpisodeOver) ==
              embert::v1::FAILURE_REASON_EPISODE_OVER);

namespace embert::sim_worker {
namespace {

void FillMetrics(const sim::EpisodeMetrics& m, v1::EpisodeMetrics* out) {
  out->set_success(m.success);
  out->set_goal_conditions_met(static_cast<uint32_t>(m.goal_met));
  out->set_goal_conditions_total(static_cast<uint32_t>(m.goal_total));
  out->set_path_length(static_cast<uint32_t>(m.path_length));
  out->set_expert_length(static_cast<uint32_t>(m.expert_length));
  const double weight =
      m.path_length > 0 ? std::min(1.0, static_cast<double>(m.expert_length) / m.path_length) : 1.0;
  out->set_path_weighted_success(m.success ? weight : 0.0);
  out->set_path_weighted_gc(m.goal_total > 0 ? weight * m.goal_met / m.goal_total : 0.0);
}

v1::EndReason ToProtoEnd(EndReason r) {
  switch (r) {
    case EndReason::kStop:
      return v1::END_REASON_STOP;
    case EndReason::kMaxSteps:
      return v1::END_REASON_MAX_STEPS;
    case EndReason::kMaxFailures:
      return v1::END_REASON_MAX_FAILURES;
    case EndReason::kNone:
      break;
  }
  return v1::END_REASON_UNSPECIFIED;
}

// Acquire/Release around one call on an episode
class EpisodeCall {
 public:
  EpisodeCall(EpisodeRegistry& registry, std::shared_ptr<EpisodeEntry> entry)
      : registry_(registry), entry_(std::move(entry)) {}
  ~EpisodeCall() { registry_.Release(*entry_); }
  EpisodeEntry& entry() { return *entry_; }

 private:
  EpisodeRegistry& registry_;
  std::shared_ptr<EpisodeEntry> entry_;
};

// embert_sim_rpcs_total's children of each method, in SimulatorService::Method order
template <size_t N>
std::array<std::unique_ptr<rpc::MethodCalls>, N> MethodCounters(rpc::MetricRegistry& metrics,
                                                                const char* const (&names)[N]) {
  rpc::CounterFamily& rpcs = metrics.AddCounterFamily(
      "embert_sim_rpcs_total", "Calls of embert.v1.Simulator answered, by method and final status code.",
      {"method", "code"});
  std::array<std::unique_ptr<rpc::MethodCalls>, N> out;
  for (size_t i = 0; i < N; ++i) out[i] = std::make_unique<rpc::MethodCalls>(rpcs, names[i]);
  return out;
}

constexpr const char* kMethodNames[] = {"ListTasks",      "CreateEpisode", "Act",
                                        "GetObservation", "CloseEpisode",  "GetExpertAction"};

}  // namespace

SimulatorService::SimulatorService(const SimServiceConfig& config, RenderPool* pool)
    : config_(config),
      pool_(pool),
      calls_("embert-sim"),
      calls_by_method_(MethodCounters(metrics_, kMethodNames)),
      actions_(metrics_.AddCounterFamily(
          "embert_sim_actions_total",
          "Actions applied, by outcome: success or the failure reason (sim FailureName, e.g. blocked).",
          {"outcome"})),
      render_seconds_(metrics_.AddHistogram("embert_sim_render_seconds",
                                            "Time rendering one observation's four views.",
                                            rpc::LatencyBucketsSeconds())),
      perception_seconds_(metrics_.AddHistogram(
          "embert_sim_perception_seconds",
          "Time of perception (detections, masks, features) over one observation's four views.",
          rpc::LatencyBucketsSeconds())),
      render_queue_seconds_(metrics_.AddHistogram(
          "embert_sim_render_queue_wait_seconds",
          "Time a CreateEpisode, Act or GetObservation call waited for a render thread.",
          rpc::LatencyBucketsSeconds())),
      catalog_(config.alfred_root),
      registry_(config.max_episodes, config.tenant_max_episodes) {
  metrics_.AddGaugeFunction("embert_sim_episodes", "Open episodes.", [this] { return registry_.size(); });
  auto read = [](const std::atomic<uint64_t>& c) { return [&c] { return static_cast<double>(c.load()); }; };
  metrics_.AddCounterFunction("embert_sim_episodes_created_total", "Episodes created.",
                              read(stats_.episodes_created));
  metrics_.AddCounterFunction("embert_sim_episodes_closed_total", "Episodes closed by CloseEpisode.",
                              read(stats_.episodes_closed));
  metrics_.AddCounterFunction("embert_sim_episodes_expired_total",
                              "Episodes dropped after their idle timeout.", read(stats_.episodes_expired));
  metrics_.AddCounterFunction("embert_sim_episodes_restored_total",
                              "Episodes rebuilt from the state_dir at start-up.",
                              read(stats_.episodes_restored));
  metrics_.AddCounterFunction("embert_sim_acts_replayed_total",
                              "Retried Acts answered with the stored response (ActRequest.step).",
                              read(stats_.acts_replayed));
  metrics_.AddCounterFunction(
      "embert_sim_calls_abandoned_total",
      "Calls dropped unapplied: their deadline passed or they were cancelled in the render queue.",
      read(stats_.calls_abandoned));
  metrics_.AddCounterFunction("embert_sim_state_write_errors_total",
                              "Episode journal records that could not be written.",
                              read(stats_.state_write_errors));
}

absl::Status SimulatorService::Abandoned(const grpc::CallbackServerContext& context, absl::Time queued_at,
                                         absl::Time now) {
  const absl::Time deadline = absl::FromChrono(context.deadline());
  if (now >= deadline) {
    return absl::DeadlineExceededError(
        absl::StrCat("the call's deadline passed ", absl::FormatDuration(now - deadline),
                     " before a render thread took it (queued ", absl::FormatDuration(now - queued_at),
                     "); nothing was applied"));
  }
  if (context.IsCancelled()) {
    return absl::CancelledError("the call was cancelled before a render thread took it; nothing was applied");
  }
  return absl::OkStatus();
}

absl::Status SimulatorService::ObserveTimed(Episode& episode, RenderSlot& slot, const ObserveOptions& options,
                                            v1::Observation* out) {
  absl::Status s = Observe(episode, slot, options, out);
  if (s.ok()) {
    render_seconds_.Observe(episode.panorama().panorama().render_seconds);
    perception_seconds_.Observe(episode.panorama().panorama().perception_seconds);
  }
  return s;
}

void SimulatorService::RecordRefusal(const absl::Status& status) {
  if (status.ok()) return;
  if (status.code() == absl::StatusCode::kInvalidArgument) stats_.invalid_requests++;
  spdlog::debug("event=refused code={} message=\"{}\"", absl::StatusCodeToString(status.code()),
                std::string(status.message()));
}

void SimulatorService::ExpireIdleEpisodes() {
  for (const std::string& id : registry_.ExpireIdle()) {
    if (journal_ != nullptr) journal_->Remove(id);
    stats_.episodes_expired++;
    spdlog::info("event=episode_expired episode={}", id);
  }
}

absl::Status SimulatorService::DoListTasks(const v1::ListTasksRequest& r, v1::ListTasksResponse* out) {
  if (absl::Status s = ValidateListTasks(r); !s.ok()) return s;
  if (r.split().rfind("generated/", 0) == 0) {
    // ValidateListTasks has bounded the limit and seed + limit
    const uint32_t count = r.limit() > 0 ? r.limit() : kDefaultGeneratedListLimit;
    auto tasks = catalog_.ListGenerated(r.split().substr(10), r.seed(), count);
    if (!tasks.ok()) return tasks.status();
    for (const TaskListing& t : *tasks) {
      v1::TaskInfo* info = out->add_tasks();
      info->mutable_ref()->mutable_generated()->set_split(t.generated_split);
      info->mutable_ref()->mutable_generated()->set_seed(t.generated_seed);
      info->set_task_type(t.task_type);
      info->set_scene(t.scene);
      info->set_num_annotations(static_cast<uint32_t>(t.num_annotations));
      info->set_expert_steps(static_cast<uint32_t>(t.expert_steps));
      info->set_goal(t.goal);
    }
    return absl::OkStatus();
  }
  int total = 0;
  auto tasks = catalog_.List(r.split(), r.task_type(), r.offset(), r.limit(), &total);
  if (!tasks.ok()) return tasks.status();
  for (const TaskListing& t : *tasks) {
    v1::TaskInfo* info = out->add_tasks();
    info->mutable_ref()->set_alfred(t.ref);
    info->set_task_type(t.task_type);
    info->set_scene(t.scene);
    info->set_num_annotations(static_cast<uint32_t>(t.num_annotations));
    info->set_expert_steps(static_cast<uint32_t>(t.expert_steps));
    info->set_goal(t.goal);
  }
  out->set_total(static_cast<uint32_t>(total));
  return absl::OkStatus();
}

absl::Status SimulatorService::DoCreateEpisode(const v1::CreateEpisodeRequest& r, const std::string& tenant,
                                               RenderSlot& slot, v1::CreateEpisodeResponse* out) {
  if (absl::Status s = ValidateCreateEpisode(r, config_.idle_timeout_s); !s.ok()) return s;
  if (AnswerRetriedCreate(r, tenant, out)) return absl::OkStatus();
  // an unknown task is NOT_FOUND even when the server is full
  absl::StatusOr<sim::ReplayEpisode> task = LoadTask(r);
  if (!task.ok()) return task.status();
  if (absl::Status s = registry_.Reserve(tenant); !s.ok()) return s;
  absl::StatusOr<std::shared_ptr<EpisodeEntry>> entry =
      OpenEpisode(r, *std::move(task), tenant, r.episode_id(), slot, out);
  if (!entry.ok()) {
    registry_.Unreserve(tenant);
    return entry.status();
  }
  if (journal_ != nullptr) {
    state::v1::EpisodeStart start;
    start.set_episode_id((*entry)->id);
    start.set_tenant(tenant);
    *start.mutable_request() = r;
    start.set_idle_timeout_s(out->idle_timeout_s());
    if (absl::Status s = journal_->Start(start); !s.ok()) {
      // an episode that could not be made durable is not created
      registry_.Remove((*entry)->id, tenant).IgnoreError();
      journal_->Remove((*entry)->id);
      return absl::UnavailableError(absl::StrCat("the episode could not be made durable: ", s.message()));
    }
  }
  stats_.episodes_created++;
  spdlog::info("event=episode_created episode={} tenant={} task={} annotation={} max_steps={}", (*entry)->id,
               rpc::QuotedValue(tenant), out->task_type(), r.annotation(), out->max_steps());
  return absl::OkStatus();
}

bool SimulatorService::AnswerRetriedCreate(const v1::CreateEpisodeRequest& r, const std::string& tenant,
                                           v1::CreateEpisodeResponse* out) {
  if (r.episode_id().empty()) return false;
  absl::StatusOr<std::shared_ptr<EpisodeEntry>> found = registry_.Acquire(r.episode_id(), tenant);
  if (!found.ok()) return false;
  EpisodeCall call(registry_, *std::move(found));
  EpisodeEntry& entry = call.entry();
  absl::MutexLock l(&entry.mu);
  if (entry.first_answer == nullptr ||
      !google::protobuf::util::MessageDifferencer::Equals(*entry.created_by, r)) {
    return false;  // Add() says ALREADY_EXISTS
  }
  *out = *entry.first_answer;
  spdlog::info("event=episode_create_retried episode={} tenant={}", entry.id, rpc::QuotedValue(tenant));
  return true;
}

absl::StatusOr<sim::ReplayEpisode> SimulatorService::LoadTask(const v1::CreateEpisodeRequest& r) {
  return r.task().has_generated()
             ? catalog_.LoadGenerated(r.task().generated().split(), r.task().generated().seed(),
                                      r.task().generated().task_type(), r.annotation())
             : catalog_.Load(r.task().alfred(), r.annotation());
}

absl::StatusOr<std::shared_ptr<EpisodeEntry>> SimulatorService::OpenEpisode(
    const v1::CreateEpisodeRequest& r, sim::ReplayEpisode task, const std::string& tenant,
    const std::string& id, RenderSlot& slot, v1::CreateEpisodeResponse* out) {
  EpisodeLimits limits;
  if (r.options().max_steps() > 0) limits.max_steps = static_cast<int>(r.options().max_steps());
  if (r.options().max_failures() > 0) {
    limits.max_failures = static_cast<int>(r.options().max_failures());
  }
  const std::string name = task.name;
  const absl::Time t0 = absl::Now();
  auto episode = Episode::Create(std::move(task), limits);
  if (!episode.ok()) {
    return absl::Status(episode.status().code(),
                        absl::StrCat("task ", name, ": ", episode.status().message()));
  }
  Episode& e = **episode;
  const absl::Time t1 = absl::Now();
  ObserveOptions observe{r.include_frames(), r.options().include_labels()};
  if (absl::Status s = ObserveTimed(e, slot, observe, out->mutable_observation()); !s.ok()) return s;
  out->mutable_timing()->set_world_ms(absl::ToDoubleMilliseconds(t1 - t0));
  out->mutable_timing()->set_render_ms(absl::ToDoubleMilliseconds(absl::Now() - t1));
  const int idle_s = r.options().idle_timeout_s() > 0 ? static_cast<int>(r.options().idle_timeout_s())
                                                      : config_.idle_timeout_s;
  out->set_goal(e.task().goal);
  for (const std::string& s : e.task().instructions) out->add_instructions(s);
  out->set_task_type(sim::TaskTypeName(e.task().task.type));
  out->set_scene(e.task().scene.name);
  out->set_expert_steps(static_cast<uint32_t>(e.task().expert.size()));
  out->set_max_steps(static_cast<uint32_t>(limits.max_steps));
  out->set_max_failures(static_cast<uint32_t>(limits.max_failures));
  out->set_idle_timeout_s(static_cast<uint32_t>(idle_s));
  absl::StatusOr<std::shared_ptr<EpisodeEntry>> entry =
      registry_.Add(tenant, std::move(*episode), absl::Seconds(idle_s), r.options().include_labels(), id);
  if (!entry.ok()) return entry.status();
  out->set_episode_id((*entry)->id);
  absl::MutexLock l(&(*entry)->mu);
  (*entry)->created_by = std::make_unique<v1::CreateEpisodeRequest>(r);
  (*entry)->first_answer = std::make_unique<v1::CreateEpisodeResponse>(*out);
  return entry;
}

absl::Status SimulatorService::DoAct(const v1::ActRequest& r, const std::string& tenant, RenderSlot& slot,
                                     v1::ActResponse* out) {
  auto acquired = registry_.Acquire(r.episode_id(), tenant);
  if (!acquired.ok()) {
    // a malformed request says what is wrong with it before an unknown id does
    if (auto checked = ValidateAct(r, slot.renderer->width(), slot.renderer->height()); !checked.ok()) {
      return checked.status();
    }
    return acquired.status();
  }
  EpisodeCall call(registry_, std::move(*acquired));
  EpisodeEntry& entry = call.entry();
  absl::MutexLock l(&entry.mu);
  Episode& e = *entry.episode;
  if (r.has_step()) {
    const uint32_t next = static_cast<uint32_t>(e.steps());
    if (r.step() + 1 == next && entry.last_act != nullptr) {
      // a retry of the action just applied: its answer again, the world unchanged
      const v1::ServerTiming timing = out->timing();
      *out = *entry.last_act;
      *out->mutable_timing() = timing;
      stats_.acts_replayed++;
      spdlog::info("event=act_replayed episode={} step={}", entry.id, r.step());
      return absl::OkStatus();
    }
    if (r.step() != next) {
      return absl::FailedPreconditionError(
          absl::StrCat("step = ", r.step(), ", but the episode's next step is ", next,
                       next > 0 ? absl::StrCat(" (", next - 1, " repeats the last)") : ""));
    }
  }
  if (absl::Status s = ApplyAct(entry, r, slot, out); !s.ok()) return s;
  if (journal_ != nullptr) {
    v1::ActRequest logged = r;
    logged.set_step(static_cast<uint32_t>(e.steps() - 1));
    if (absl::Status s = journal_->Act(entry.id, logged); !s.ok()) {
      stats_.state_write_errors++;
      spdlog::error("event=state_write_failed episode={} step={} error=\"{}\"", entry.id, logged.step(),
                    std::string(s.message()));
    }
  }
  return absl::OkStatus();
}

absl::Status SimulatorService::ApplyAct(EpisodeEntry& entry, const v1::ActRequest& r, RenderSlot& slot,
                                        v1::ActResponse* out) {
  auto checked = ValidateAct(r, slot.renderer->width(), slot.renderer->height());
  if (!checked.ok()) return checked.status();
  Episode& e = *entry.episode;
  // a CreateEpisode retried from now on would find the episode moved on
  entry.created_by.reset();
  entry.first_answer.reset();
  const sim::PixelMask* mask = checked->mask ? &*checked->mask : nullptr;
  const absl::Time t0 = absl::Now();
  auto outcome = e.Act(checked->type, r.object_id(), mask);
  if (!outcome.ok()) return outcome.status();
  const absl::Time t1 = absl::Now();
  actions_.WithLabels({outcome->result.success ? "success" : sim::FailureName(outcome->result.reason)})
      .Increment();
  v1::ActionResult* result = out->mutable_result();
  result->set_action(r.action());
  result->set_success(outcome->result.success);
  if (!outcome->result.success) {
    result->set_error_message(outcome->result.message);
    // the wire enum has the simulator's numbers (common.proto FailureReason)
    result->set_failure_reason(static_cast<v1::FailureReason>(outcome->result.reason));
  }
  out->set_target_object_id(outcome->target_id);
  out->set_target_class(outcome->target_class);
  out->set_target_iou(outcome->target_iou);
  ObserveOptions observe{r.include_frames(), entry.labels};
  if (absl::Status s = ObserveTimed(e, slot, observe, out->mutable_observation()); !s.ok()) return s;
  out->mutable_timing()->set_world_ms(absl::ToDoubleMilliseconds(t1 - t0));
  out->mutable_timing()->set_render_ms(absl::ToDoubleMilliseconds(absl::Now() - t1));
  out->set_done(outcome->done);
  out->set_end_reason(ToProtoEnd(outcome->end_reason));
  const sim::GoalStatus goal = e.Goal();
  out->set_goal_conditions_met(static_cast<uint32_t>(goal.met));
  out->set_goal_conditions_total(static_cast<uint32_t>(goal.total));
  if (outcome->done) {
    FillMetrics(e.Metrics(), out->mutable_metrics());
    spdlog::info("event=episode_done episode={} end={} steps={} success={}", entry.id,
                 EndReasonName(outcome->end_reason), e.steps(), goal.success());
  }
  entry.last_act = std::make_unique<v1::ActResponse>(*out);  // for a retry of this action
  return absl::OkStatus();
}

absl::Status SimulatorService::OpenStateDir(bool sync) {
  if (config_.state_dir.empty()) return absl::OkStatus();
  auto journal = EpisodeJournal::Open(config_.state_dir, sync);
  if (!journal.ok()) return journal.status();
  journal_ = *std::move(journal);
  return absl::OkStatus();
}

int SimulatorService::RestoreEpisodes(RenderSlot& slot) {
  if (journal_ == nullptr) return 0;
  const absl::Time t0 = absl::Now();
  EpisodeJournal::Loaded loaded = journal_->Load();
  for (const std::string& line : loaded.repaired)
    spdlog::warn("event=episode_log_repaired detail=\"{}\"", line);
  for (const std::string& line : loaded.dropped) spdlog::warn("event=episode_dropped detail=\"{}\"", line);
  int restored = 0;
  for (const EpisodeJournal::Stored& stored : loaded.episodes) {
    const state::v1::EpisodeStart& start = stored.start;
    // the same code as CreateEpisode and Act, so the world and the last answer come out as they were
    absl::StatusOr<sim::ReplayEpisode> task = LoadTask(start.request());
    absl::Status s = task.ok() ? registry_.Reserve(start.tenant()) : task.status();
    v1::CreateEpisodeResponse created;
    absl::StatusOr<std::shared_ptr<EpisodeEntry>> entry =
        s.ok() ? OpenEpisode(start.request(), *std::move(task), start.tenant(), start.episode_id(), slot,
                             &created)
               : s;
    if (s.ok() && !entry.ok()) registry_.Unreserve(start.tenant());
    if (entry.ok()) {
      absl::MutexLock l(&(*entry)->mu);
      for (const v1::ActRequest& act : stored.acts) {
        v1::ActResponse ignored;
        if (s = ApplyAct(**entry, act, slot, &ignored); !s.ok()) break;
      }
    }
    if (!entry.ok() || !s.ok()) {
      const absl::Status why = entry.ok() ? s : entry.status();
      spdlog::warn("event=episode_dropped episode={} detail=\"cannot replay: {}\"", start.episode_id(),
                   std::string(why.message()));
      if (entry.ok()) registry_.Remove(start.episode_id(), start.tenant()).IgnoreError();
      journal_->Remove(start.episode_id());
      continue;
    }
    ++restored;
    stats_.episodes_restored++;
    spdlog::info("event=episode_restored episode={} tenant={} steps={}", start.episode_id(),
                 rpc::QuotedValue(start.tenant()), stored.acts.size());
  }
  spdlog::info("event=state_dir_opened dir={} restored={} dropped={} bytes={} ms={:.1f}", config_.state_dir,
               restored, loaded.dropped.size() + (loaded.episodes.size() - static_cast<size_t>(restored)),
               journal_->bytes(), absl::ToDoubleMilliseconds(absl::Now() - t0));
  return restored;
}

absl::Status SimulatorService::DoGetObservation(const v1::GetObservationRequest& r, const std::string& tenant,
                                                RenderSlot& slot, v1::Observation* out) {
  if (absl::Status s = ValidateEpisodeId(r.episode_id()); !s.ok()) return s;
  auto acquired = registry_.Acquire(r.episode_id(), tenant);
  if (!acquired.ok()) return acquired.status();
  EpisodeCall call(registry_, std::move(*acquired));
  absl::MutexLock l(&call.entry().mu);
  return ObserveTimed(*call.entry().episode, slot, {r.include_frames(), call.entry().labels}, out);
}

absl::Status SimulatorService::DoGetExpertAction(const v1::GetExpertActionRequest& r,
                                                 const std::string& tenant,
                                                 v1::GetExpertActionResponse* out) {
  if (absl::Status s = ValidateEpisodeId(r.episode_id()); !s.ok()) return s;
  auto acquired = registry_.Acquire(r.episode_id(), tenant);
  if (!acquired.ok()) return acquired.status();
  EpisodeCall call(registry_, std::move(*acquired));
  absl::MutexLock l(&call.entry().mu);
  Episode& e = *call.entry().episode;
  absl::StatusOr<sim::CorrectiveExpert::Label> label = e.ExpertAction();
  if (!label.ok()) return label.status();
  const sim::ExpertStep* step = &label->step;
  out->set_action(ToProtoAction(step->type));
  out->set_action_name(sim::ActionName(step->type));
  out->set_on_plan(label->on_plan);
  out->set_plan_index(static_cast<uint32_t>(label->plan_index));
  out->set_plan_length(static_cast<uint32_t>(e.task().expert.size()));
  out->set_instruction_index(static_cast<uint32_t>(std::max(0, step->subgoal)));
  const sim::LabelObjects objects = sim::LabelTargets(e.world(), e.task().expert, *label);
  out->set_navigation_object_id(objects.navigation_object_id);
  out->set_receptacle_object_id(objects.receptacle_object_id);
  out->set_plan_failure(e.plan_failure());
  if (sim::IsInteraction(step->type)) {
    out->set_object_id(step->target_id);
    const sim::ObjectHandle h = e.world().FindById(step->target_id);
    if (h != sim::kNoObject) {
      // the target's pixels in the front view the client last saw
      for (const sim::MaskRun& run : sim::EncodeMaskRuns(sim::MaskOfObject(e.front_instances(), h))) {
        out->mutable_mask()->add_rle(static_cast<uint32_t>(run.start));
        out->mutable_mask()->add_rle(static_cast<uint32_t>(run.length));
      }
    }
  }
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* SimulatorService::ListTasks(grpc::CallbackServerContext* context,
                                                      const grpc::ByteBuffer* raw,
                                                      grpc::ByteBuffer* raw_response) {
  rpc::ParsedCall<v1::ListTasksRequest, v1::ListTasksResponse>* call;
  absl::Status s;
  grpc::ServerUnaryReactor* reactor = rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &s);
  if (s.ok()) s = DoListTasks(call->request(), &call->response());
  Finish(reactor, call, s, Method::kListTasks);
  return reactor;
}

template <typename Request, typename Response>
grpc::ServerUnaryReactor* SimulatorService::OnRenderThread(
    Method method, grpc::CallbackServerContext* context, const grpc::ByteBuffer* raw,
    grpc::ByteBuffer* raw_response,
    std::function<absl::Status(const Request&, const std::string& tenant, Response*, RenderSlot&,
                               absl::Duration queued)>
        work) {
  rpc::ParsedCall<Request, Response>* call;
  absl::Status admitted;
  grpc::ServerUnaryReactor* reactor =
      rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &admitted);
  if (!admitted.ok()) {
    Finish(reactor, call, admitted, method);
    return reactor;
  }
  const absl::Time queued_at = absl::Now();
  bool queued = pool_->Submit(
      [this, method, context, reactor, call, work = std::move(work), queued_at](RenderSlot& slot) {
        const absl::Time now = absl::Now();
        render_queue_seconds_.Observe(absl::ToDoubleSeconds(now - queued_at));
        // nobody waits for a call whose deadline passed or that was cancelled in the queue:
        // leave the episode as it is, so that a retry applies the action once
        if (absl::Status gone = Abandoned(*context, queued_at, now); !gone.ok()) {
          stats_.calls_abandoned++;
          Finish(reactor, call, gone, method);
          return;
        }
        Finish(reactor, call, work(call->request(), call->tenant(), &call->response(), slot, now - queued_at),
               method);
      });
  if (!queued) Finish(reactor, call, absl::UnavailableError("embert-sim is shutting down"), method);
  return reactor;
}

grpc::ServerUnaryReactor* SimulatorService::CreateEpisode(grpc::CallbackServerContext* context,
                                                          const grpc::ByteBuffer* raw,
                                                          grpc::ByteBuffer* raw_response) {
  return OnRenderThread<v1::CreateEpisodeRequest, v1::CreateEpisodeResponse>(
      Method::kCreateEpisode, context, raw, raw_response,
      [this](const v1::CreateEpisodeRequest& request, const std::string& tenant,
             v1::CreateEpisodeResponse* response, RenderSlot& slot, absl::Duration queued) {
        response->mutable_timing()->set_queue_ms(absl::ToDoubleMilliseconds(queued));
        return DoCreateEpisode(request, tenant, slot, response);
      });
}

grpc::ServerUnaryReactor* SimulatorService::Act(grpc::CallbackServerContext* context,
                                                const grpc::ByteBuffer* raw, grpc::ByteBuffer* raw_response) {
  return OnRenderThread<v1::ActRequest, v1::ActResponse>(
      Method::kAct, context, raw, raw_response,
      [this](const v1::ActRequest& request, const std::string& tenant, v1::ActResponse* response,
             RenderSlot& slot, absl::Duration queued) {
        response->mutable_timing()->set_queue_ms(absl::ToDoubleMilliseconds(queued));
        return DoAct(request, tenant, slot, response);
      });
}

grpc::ServerUnaryReactor* SimulatorService::GetObservation(grpc::CallbackServerContext* context,
                                                           const grpc::ByteBuffer* raw,
                                                           grpc::ByteBuffer* raw_response) {
  return OnRenderThread<v1::GetObservationRequest, v1::Observation>(
      Method::kGetObservation, context, raw, raw_response,
      [this](const v1::GetObservationRequest& request, const std::string& tenant, v1::Observation* response,
             RenderSlot& slot, absl::Duration) { return DoGetObservation(request, tenant, slot, response); });
}

absl::Status SimulatorService::DoCloseEpisode(const v1::CloseEpisodeRequest& r, const std::string& tenant,
                                              v1::CloseEpisodeResponse* out) {
  if (absl::Status s = ValidateEpisodeId(r.episode_id()); !s.ok()) return s;
  auto entry = registry_.Remove(r.episode_id(), tenant);
  if (!entry.ok()) return entry.status();
  if (journal_ != nullptr) journal_->Remove((*entry)->id);
  absl::MutexLock l(&(*entry)->mu);
  const Episode& e = *(*entry)->episode;
  out->set_steps(static_cast<uint32_t>(e.steps()));
  FillMetrics(e.Metrics(), out->mutable_metrics());
  stats_.episodes_closed++;
  spdlog::info("event=episode_closed episode={} steps={}", (*entry)->id, e.steps());
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* SimulatorService::CloseEpisode(grpc::CallbackServerContext* context,
                                                         const grpc::ByteBuffer* raw,
                                                         grpc::ByteBuffer* raw_response) {
  rpc::ParsedCall<v1::CloseEpisodeRequest, v1::CloseEpisodeResponse>* call;
  absl::Status s;
  grpc::ServerUnaryReactor* reactor = rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &s);
  if (s.ok()) s = DoCloseEpisode(call->request(), call->tenant(), &call->response());
  Finish(reactor, call, s, Method::kCloseEpisode);
  return reactor;
}

grpc::ServerUnaryReactor* SimulatorService::GetExpertAction(grpc::CallbackServerContext* context,
                                                            const grpc::ByteBuffer* raw,
                                                            grpc::ByteBuffer* raw_response) {
  rpc::ParsedCall<v1::GetExpertActionRequest, v1::GetExpertActionResponse>* call;
  absl::Status s;
  grpc::ServerUnaryReactor* reactor = rpc::OpenParsedCall(calls_, context, raw, raw_response, &call, &s);
  if (s.ok()) s = DoGetExpertAction(call->request(), call->tenant(), &call->response());
  Finish(reactor, call, s, Method::kGetExpertAction);
  return reactor;
}

}  // namespace embert::sim_worker
