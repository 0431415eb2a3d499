#include "embert/client/episode_runner.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/client/channel.h"
#include "embert/client/episode_loop.h"
#include "embert/panorama/panorama.h"

namespace embert::client {
namespace {

bool IsInteraction(v1::Action a) { return a >= v1::ACTION_PICKUP_OBJECT && a <= v1::ACTION_SLICE_OBJECT; }

// an episode as RunEpisode runs it: its calls and what it has found out so far
struct Run {
  const EpisodeRunOptions& o;
  const ModelLimits& model;
  EpisodeRunResult result;
  EpisodeLoop loop;
  Run(const Endpoints& ep, const EpisodeRunOptions& opts)
      : o(opts), model(ep.model), loop(ep, &result.time, &result.retries) {}
};

// the episode's language and L* into the result
void TakeEpisode(const v1::CreateEpisodeResponse& episode, EpisodeRunResult* r) {
  r->task_type = episode.task_type();
  r->goal = episode.goal();
  r->instructions.assign(episode.instructions().begin(), episode.instructions().end());
  r->expert_steps = static_cast<int>(episode.expert_steps());
}

// the object ids of the detections embertd will see (the first objects_per_view of each view)
std::array<std::vector<std::string>, 4> KeptLabels(const ModelLimits& model, const v1::Panorama& p) {
  std::array<std::vector<std::string>, 4> labels;
  for (int v = 0; v < p.views_size() && v < 4; ++v) {
    const int keep = model.objects_per_view[static_cast<size_t>(v)];
    for (const v1::Detection& d : p.views(v).detections()) {
      if (static_cast<int>(labels[static_cast<size_t>(v)].size()) == keep) break;
      labels[static_cast<size_t>(v)].push_back(d.label().object_id());
    }
  }
  return labels;
}

// what the policy revised at this step, counted once per rule into the result
void CountRevisions(const v1::StepResponse& out, StepRecord* rec, EpisodeRunResult* result) {
  std::vector<std::string> rules;
  for (const v1::StepRevision& rev : out.revisions()) {
    rec->revisions.push_back(absl::StrCat(rev.rule(), ":", rev.detail()));
    ++result->revision_details[rec->revisions.back()];
    if (std::find(rules.begin(), rules.end(), rev.rule()) == rules.end()) rules.push_back(rev.rule());
  }
  for (const std::string& rule : rules) ++result->revisions[rule];
}

// the model's navigation target and chosen object into the record, its mask into the Act
void RecordModelChoice(const v1::StepResponse& out, const v1::Panorama& fitted,
                       const std::array<std::vector<std::string>, 4>& labels, StepRecord* rec,
                       v1::ActRequest* req) {
  if (out.has_navigation_target() && out.navigation_target().view() < labels.size()) {
    const v1::ObjectChoice& nav = out.navigation_target();
    const std::vector<std::string>& in_view = labels[nav.view()];
    rec->nav_view = static_cast<int>(nav.view());
    if (nav.detection() < in_view.size()) rec->nav_target = in_view[nav.detection()];
  }
  if (!IsInteraction(req->action())) return;
  rec->candidates = labels[0];
  if (!out.has_object()) return;
  rec->view = static_cast<int>(out.object().view());
  rec->detection = static_cast<int>(out.object().detection());
  rec->object_prob = out.object().prob();
  if (rec->view == 0 && rec->detection >= 0 && rec->detection < out.object_logits_size()) {
    rec->object_logit = out.object_logits(rec->detection);
  }
  const v1::Box& b = out.object().box();
  rec->box = {b.x1(), b.y1(), b.x2(), b.y2()};
  const v1::PanoramaView& front = fitted.views(0);
  if (rec->view == 0 && rec->detection >= 0 && rec->detection < front.detections_size()) {
    *req->mutable_mask() = front.detections(rec->detection).mask();
  }
}

// the model's turn: Step on embertd with the observation's panorama (moved into `step`)
absl::Status ModelTurn(Run& run, int i, v1::Observation& obs, v1::StepRequest& step, StepRecord* rec,
                       v1::ActRequest* req) {
  *step.mutable_panorama() = std::move(*obs.mutable_panorama());
  // the labels stay here: embertd gets none (panorama::FitPanorama drops them)
  std::array<std::vector<std::string>, 4> labels;
  if (run.o.details) labels = KeptLabels(run.model, step.panorama());
  panorama::FitPanorama(run.model.objects_per_view, step.mutable_panorama());
  step.set_include_tensors(run.o.details);
  v1::StepResponse out;
  if (absl::Status s = run.loop.Step(i, &step, &out); !s.ok()) return s;
  req->set_action(out.action() == v1::ACTION_UNSPECIFIED ? v1::ACTION_STOP : out.action());
  rec->action = out.action_name();
  rec->instruction_index = static_cast<int>(out.instruction_index());
  rec->instruction = out.instruction();
  CountRevisions(out, rec, &run.result);
  RecordModelChoice(out, step.panorama(), labels, rec, req);
  return absl::OkStatus();
}

// the box of a front-view mask (for the recording), in pixel edges
std::array<float, 4> MaskBox(const v1::Mask& mask, int width) {
  float x1 = 1e9f, y1 = 1e9f, x2 = -1, y2 = -1;
  const uint32_t w = static_cast<uint32_t>(width);
  for (int k = 0; k + 1 < mask.rle_size(); k += 2) {
    const uint32_t a = mask.rle(k), b = a + mask.rle(k + 1) - 1;
    const uint32_t row_a = a / w, row_b = b / w;  // the rows of the run's first and last pixel
    y1 = std::min(y1, static_cast<float>(row_a));
    y2 = std::max(y2, static_cast<float>(row_b) + 1);
    const bool one_row = row_a == row_b;
    x1 = std::min(x1, one_row ? static_cast<float>(a % w) : 0.0f);
    x2 = std::max(x2, one_row ? static_cast<float>(b % w) + 1 : static_cast<float>(w));
  }
  return {x1, y1, x2, y2};
}

// the expert's turn: GetExpertAction; it interacts through masks too, its
// target's pixels in the front view
absl::Status ExpertTurn(Run& run, const v1::Observation& obs, StepRecord* rec, v1::ActRequest* req) {
  v1::GetExpertActionResponse out;
  if (absl::Status s = run.loop.ExpertAction(&out); !s.ok()) return s;
  req->set_action(out.action());
  rec->action = out.action_name();
  rec->instruction_index = static_cast<int>(out.instruction_index());
  const std::vector<std::string>& instructions = run.result.instructions;
  if (rec->instruction_index < static_cast<int>(instructions.size())) {
    rec->instruction = instructions[static_cast<size_t>(rec->instruction_index)];
  }
  if (IsInteraction(out.action())) *req->mutable_mask() = out.mask();
  if (out.mask().rle_size() >= 2) {
    rec->view = 0;
    rec->box =
        MaskBox(out.mask(), obs.panorama().width() > 0 ? static_cast<int>(obs.panorama().width()) : 300);
  }
  return absl::OkStatus();
}

// Act on embert-sim; what happened into the record and the result
absl::Status ActOnSim(Run& run, int i, v1::ActRequest& req, StepRecord* rec, v1::ActResponse* act) {
  rec->interaction = IsInteraction(req.action());
  if (rec->action.empty()) rec->action = v1::Action_Name(req.action());
  if (absl::Status s = run.loop.Act(i, &req, act); !s.ok()) return s;
  rec->success = act->result().success();
  if (!rec->success) {
    const std::string reason = FailureReasonName(act->result().failure_reason());
    rec->failure = absl::StrCat(reason, ": ", act->result().error_message());
    ++run.result.failed_actions[absl::StrCat(rec->action, " ", reason)];
  }
  rec->target = act->target_object_id();
  return absl::OkStatus();
}

const char* EndReasonName(v1::EndReason reason) {
  switch (reason) {
    case v1::END_REASON_STOP:
      return "stop";
    case v1::END_REASON_MAX_STEPS:
      return "max_steps";
    case v1::END_REASON_MAX_FAILURES:
      return "max_failures";
    default:
      return "unknown";
  }
}

// the episode's metrics from its last Act
void Finish(const v1::ActResponse& last, EpisodeRunResult* result) {
  result->acts = static_cast<int>(result->trajectory.size());
  const v1::EpisodeMetrics& m = last.metrics();
  result->success = m.success();
  result->gc_met = static_cast<int>(m.goal_conditions_met());
  result->gc_total = static_cast<int>(m.goal_conditions_total());
  result->steps = static_cast<int>(m.path_length());
  result->expert_steps = static_cast<int>(m.expert_length());
  result->failures = static_cast<int>(last.observation().failures());
  result->plw_success = m.path_weighted_success();
  result->plw_gc = m.path_weighted_gc();
  result->end_reason = EndReasonName(last.end_reason());
}

// one turn: the agent's choice on `obs`, then Act
absl::Status RunTurn(Run& run, int i, v1::Observation& obs, v1::StepRequest& step, StepRecord* rec,
                     v1::ActResponse* act) {
  rec->step = i;
  v1::ActRequest req;
  req.set_include_frames(run.o.frames);
  if (run.o.frames && obs.panorama().views_size() > 0) {
    const int keep = run.o.all_views ? obs.panorama().views_size() : 1;
    for (int v = 0; v < keep; ++v) rec->view_pngs.push_back(obs.panorama().views(v).png());
    rec->top_down_png = obs.top_down_png();
  }
  absl::Status s = run.o.agent == AgentKind::kModel ? ModelTurn(run, i, obs, step, rec, &req)
                                                    : ExpertTurn(run, obs, rec, &req);
  if (s.ok()) s = ActOnSim(run, i, req, rec, act);
  return s;
}

// opens the episode and, for the model, the session
absl::Status Open(Run& run, v1::CreateEpisodeResponse* episode) {
  absl::StatusOr<v1::CreateEpisodeRequest> create = EpisodeRequest(run.o);
  if (!create.ok()) return create.status();
  absl::Status s = run.loop.OpenEpisode(*std::move(create), episode);
  if (!s.ok()) return s;
  TakeEpisode(*episode, &run.result);
  if (run.o.agent != AgentKind::kModel) return absl::OkStatus();
  return run.loop.OpenSession(*episode, run.o.policy, run.o.policy_options);
}

}  // namespace

absl::StatusOr<AgentKind> ParseAgentKind(const std::string& name) {
  if (name == "model") return AgentKind::kModel;
  if (name == "expert") return AgentKind::kExpert;
  return absl::InvalidArgumentError(
      absl::StrCat("--agent = \"", name, "\" is neither \"model\" nor \"expert\""));
}

const char* AgentKindName(AgentKind a) { return a == AgentKind::kModel ? "model" : "expert"; }

absl::StatusOr<ModelLimits> FetchModelLimits(v1::Agent::Stub* agent) {
  v1::ModelInfo info;
  absl::Status s = TimedCall("embertd", NoRetries(), absl::Seconds(30), [&](grpc::ClientContext* ctx) {
    return agent->GetModelInfo(ctx, v1::GetModelInfoRequest(), &info);
  });
  if (!s.ok()) return s;
  ModelLimits limits;
  limits.feature_dim = static_cast<int>(info.visual_feature_dim());
  limits.default_policy = info.default_policy();
  limits.model_dir = info.model_dir();
  for (int v = 0; v < 4 && v < info.objects_per_view_size(); ++v) {
    limits.objects_per_view[static_cast<size_t>(v)] = static_cast<int>(info.objects_per_view(v));
  }
  if (limits.feature_dim != kSimFeatureDim) {
    return absl::FailedPreconditionError(
        absl::StrCat("embertd's model (", info.model_dir(), ") has visual_feature_dim ", limits.feature_dim,
                     " but embert-sim's perception gives ", kSimFeatureDim,
                     "-float features: use a model made with visual_feature_dim ", kSimFeatureDim));
  }
  return limits;
}

TimeSplit& operator+=(TimeSplit& a, const TimeSplit& b) {
  a.sim_call_ms += b.sim_call_ms;
  a.sim_world_ms += b.sim_world_ms;
  a.sim_render_ms += b.sim_render_ms;
  a.sim_queue_ms += b.sim_queue_ms;
  a.agent_call_ms += b.agent_call_ms;
  a.model_ms += b.model_ms;
  a.agent_server_ms += b.agent_server_ms;
  return a;
}

std::string FailureReasonName(v1::FailureReason reason) {
  if (reason == v1::FAILURE_REASON_UNSPECIFIED) return "";
  const std::string& name = v1::FailureReason_Name(reason);  // FAILURE_REASON_HAND_EMPTY
  if (name.empty()) return absl::StrCat("reason_", static_cast<int>(reason));
  std::string out = name.substr(std::string("FAILURE_REASON_").size());
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

absl::StatusOr<EpisodeRunResult> RunEpisode(const Endpoints& ep, const EpisodeRunOptions& o,
                                            const std::function<void(const StepRecord&)>& on_step) {
  if (o.agent == AgentKind::kModel && ep.agent == nullptr) {
    return absl::InvalidArgumentError("the model agent needs an embertd address (--server)");
  }
  Run run(ep, o);
  run.result.task = o.task;
  run.result.annotation = o.annotation;
  v1::CreateEpisodeResponse episode;
  if (absl::Status s = Open(run, &episode); !s.ok()) return s;
  v1::Observation obs = std::move(*episode.mutable_observation());
  v1::StepRequest step;
  v1::ActResponse act;
  for (int i = 0;; ++i) {
    StepRecord rec;
    if (absl::Status s = RunTurn(run, i, obs, step, &rec, &act); !s.ok()) return s;
    if (on_step) on_step(rec);
    run.result.trajectory.push_back(std::move(rec));
    if (act.done()) break;
    // the next step tells the agent what happened to this one
    *step.mutable_last_action_result() = act.result();
    obs = std::move(*act.mutable_observation());
  }
  Finish(act, &run.result);
  run.loop.Close();
  return std::move(run.result);
}

}  // namespace embert::client
