#include "embert/client/episode_runner.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <string>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "embert/client/channel.h"
#include "embert/panorama/panorama.h"

namespace embert::client {
namespace {

// an RPC's status, prefixed with the service that gave it
absl::Status Named(const char* service, const grpc::Status& s) {
  absl::Status a = FromGrpcStatus(s);
  if (a.code() == absl::StatusCode::kUnavailable || a.code() == absl::StatusCode::kDeadlineExceeded) {
    return absl::Status(a.code(), absl::StrCat(service, " is unreachable or went away: ", a.message()));
  }
  return absl::Status(a.code(), absl::StrCat(service, ": ", a.message()));
}

void SetDeadline(grpc::ClientContext* ctx, absl::Duration timeout) {
  ctx->set_deadline(absl::ToChronoTime(absl::Now() + timeout));
}

bool IsInteraction(v1::Action a) { return a >= v1::ACTION_PICKUP_OBJECT && a <= v1::ACTION_SLICE_OBJECT; }

// closes what was opened, whatever happens in between
struct Cleanup {
  const Endpoints& ep;
  std::string episode_id, session_id;
  ~Cleanup() {
    if (!episode_id.empty()) {
      grpc::ClientContext ctx;
      SetDeadline(&ctx, absl::Seconds(5));
      SetSessionKey(&ctx, episode_id);
      v1::CloseEpisodeRequest r;
      r.set_episode_id(episode_id);
      v1::CloseEpisodeResponse out;
      ep.sim->CloseEpisode(&ctx, r, &out);
    }
    if (!session_id.empty() && ep.agent != nullptr) {
      grpc::ClientContext ctx;
      SetDeadline(&ctx, absl::Seconds(5));
      SetSessionKey(&ctx, session_id);
      v1::CloseSessionRequest r;
      r.set_session_id(session_id);
      v1::CloseSessionResponse out;
      ep.agent->CloseSession(&ctx, r, &out);
    }
  }
};

void AddTiming(const v1::ServerTiming& t, TimeSplit* split) {
  split->sim_world_ms += t.world_ms();
  split->sim_render_ms += t.render_ms();
  split->sim_queue_ms += t.queue_ms();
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
  grpc::ClientContext ctx;
  SetDeadline(&ctx, absl::Seconds(30));
  v1::ModelInfo info;
  grpc::Status s = agent->GetModelInfo(&ctx, v1::GetModelInfoRequest(), &info);
  if (!s.ok()) return Named("embertd", s);
  ModelLimits limits;
  limits.feature_dim = static_cast<int>(info.visual_feature_dim());
  limits.default_policy = info.default_policy();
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
  EpisodeRunResult result;
  result.task = o.task;
  result.annotation = o.annotation;
  Cleanup cleanup{ep, "", ""};

  v1::CreateEpisodeRequest create;
  if (o.task.rfind("generated/", 0) == 0) {
    // generated/<split>/<seed>[/<task_type>]
    std::vector<std::string> parts = absl::StrSplit(o.task, '/');
    uint64_t seed = 0;
    if (parts.size() < 3 || parts.size() > 4 || !absl::SimpleAtoi(parts[2], &seed)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--task = \"", o.task, "\" is not generated/<split>/<seed>[/<task_type>]"));
    }
    create.mutable_task()->mutable_generated()->set_split(parts[1]);
    create.mutable_task()->mutable_generated()->set_seed(seed);
    if (parts.size() == 4) create.mutable_task()->mutable_generated()->set_task_type(parts[3]);
  } else {
    create.mutable_task()->set_alfred(o.task);
  }
  create.set_annotation(static_cast<uint32_t>(o.annotation));
  create.mutable_options()->set_max_steps(static_cast<uint32_t>(o.max_steps));
  create.mutable_options()->set_max_failures(static_cast<uint32_t>(o.max_failures));
  create.mutable_options()->set_include_labels(o.details);
  create.set_include_frames(o.frames);
  v1::CreateEpisodeResponse episode;
  {
    absl::Time t0 = absl::Now();
    grpc::Status s = CallWithRetries(
        ep.retry, ep.rpc_timeout,
        [&](grpc::ClientContext* ctx) {
          ProposeSessionId(ctx, create.mutable_episode_id());
          return ep.sim->CreateEpisode(ctx, create, &episode);
        },
        &result.retries);
    result.time.sim_call_ms += absl::ToDoubleMilliseconds(absl::Now() - t0);
    if (!s.ok()) return Named("embert-sim", s);
  }
  cleanup.episode_id = episode.episode_id();
  AddTiming(episode.timing(), &result.time);
  result.task_type = episode.task_type();
  result.goal = episode.goal();
  result.instructions.assign(episode.instructions().begin(), episode.instructions().end());
  result.expert_steps = static_cast<int>(episode.expert_steps());

  if (o.agent == AgentKind::kModel) {
    v1::CreateSessionRequest r;
    r.set_goal(episode.goal());
    for (const std::string& s : episode.instructions()) r.add_instructions(s);
    r.mutable_options()->set_policy(o.policy);
    for (const auto& [key, value] : o.policy_options) {
      (*r.mutable_options()->mutable_policy_options())[key] = value;
    }
    v1::CreateSessionResponse session;
    absl::Time t0 = absl::Now();
    grpc::Status s = CallWithRetries(
        ep.retry, ep.rpc_timeout,
        [&](grpc::ClientContext* ctx) {
          ProposeSessionId(ctx, r.mutable_session_id());
          return ep.agent->CreateSession(ctx, r, &session);
        },
        &result.retries);
    result.time.agent_call_ms += absl::ToDoubleMilliseconds(absl::Now() - t0);
    if (!s.ok()) return Named("embertd", s);
    cleanup.session_id = session.session_id();
  }

  v1::Observation obs = std::move(*episode.mutable_observation());
  v1::StepRequest step;
  step.set_session_id(cleanup.session_id);
  v1::ActResponse act;
  for (int i = 0;; ++i) {
    StepRecord rec;
    rec.step = i;
    v1::ActRequest req;
    req.set_episode_id(cleanup.episode_id);
    req.set_include_frames(o.frames);
    if (o.frames && obs.panorama().views_size() > 0) {
      const int keep = o.all_views ? obs.panorama().views_size() : 1;
      for (int v = 0; v < keep; ++v) rec.view_pngs.push_back(obs.panorama().views(v).png());
      rec.top_down_png = obs.top_down_png();
    }
    if (o.agent == AgentKind::kModel) {
      *step.mutable_panorama() = std::move(*obs.mutable_panorama());
      // the labels stay here: embertd gets none (panorama::FitPanorama drops them)
      std::array<std::vector<std::string>, 4> labels;
      for (int v = 0; o.details && v < step.panorama().views_size() && v < 4; ++v) {
        const int keep = ep.model.objects_per_view[static_cast<size_t>(v)];
        for (const v1::Detection& d : step.panorama().views(v).detections()) {
          if (static_cast<int>(labels[static_cast<size_t>(v)].size()) == keep) break;
          labels[static_cast<size_t>(v)].push_back(d.label().object_id());
        }
      }
      panorama::FitPanorama(ep.model.objects_per_view, step.mutable_panorama());
      step.set_include_tensors(o.details);
      step.set_step(static_cast<uint32_t>(i));  // one Step per Act: a retry could not apply it twice
      v1::StepResponse out;
      absl::Time t0 = absl::Now();
      grpc::Status s = CallWithRetries(
          ep.retry, ep.rpc_timeout, [&](grpc::ClientContext* ctx) { return ep.agent->Step(ctx, step, &out); },
          &result.retries, cleanup.session_id);
      result.time.agent_call_ms += absl::ToDoubleMilliseconds(absl::Now() - t0);
      if (!s.ok()) return Named("embertd", s);
      const v1::StepTiming& t = out.timing();
      result.time.model_ms += t.batch_size() > 1 ? t.model_ms() / t.batch_size() : t.model_ms();
      result.time.agent_server_ms += t.server_ms();
      req.set_action(out.action() == v1::ACTION_UNSPECIFIED ? v1::ACTION_STOP : out.action());
      rec.action = out.action_name();
      rec.instruction_index = static_cast<int>(out.instruction_index());
      rec.instruction = out.instruction();
      std::vector<std::string> rules;  // a step counts once per rule
      for (const v1::StepRevision& rev : out.revisions()) {
        rec.revisions.push_back(absl::StrCat(rev.rule(), ":", rev.detail()));
        ++result.revision_details[rec.revisions.back()];
        if (std::find(rules.begin(), rules.end(), rev.rule()) == rules.end()) rules.push_back(rev.rule());
      }
      for (const std::string& rule : rules) ++result.revisions[rule];
      if (out.has_navigation_target() && out.navigation_target().view() < labels.size()) {
        const v1::ObjectChoice& nav = out.navigation_target();
        const std::vector<std::string>& in_view = labels[nav.view()];
        rec.nav_view = static_cast<int>(nav.view());
        if (nav.detection() < in_view.size()) rec.nav_target = in_view[nav.detection()];
      }
      if (IsInteraction(req.action())) rec.candidates = labels[0];
      if (IsInteraction(req.action()) && out.has_object()) {
        rec.view = static_cast<int>(out.object().view());
        rec.detection = static_cast<int>(out.object().detection());
        rec.object_prob = out.object().prob();
        if (rec.view == 0 && rec.detection >= 0 && rec.detection < out.object_logits_size()) {
          rec.object_logit = out.object_logits(rec.detection);
        }
        rec.box = {out.object().box().x1(), out.object().box().y1(), out.object().box().x2(),
                   out.object().box().y2()};
        const v1::PanoramaView& front = step.panorama().views(0);
        if (rec.view == 0 && rec.detection >= 0 && rec.detection < front.detections_size()) {
          *req.mutable_mask() = front.detections(rec.detection).mask();
        }
      }
    } else {
      v1::GetExpertActionRequest r;
      r.set_episode_id(cleanup.episode_id);
      v1::GetExpertActionResponse out;
      absl::Time t0 = absl::Now();
      grpc::Status s = CallWithRetries(
          ep.retry, ep.rpc_timeout,
          [&](grpc::ClientContext* ctx) { return ep.sim->GetExpertAction(ctx, r, &out); }, &result.retries,
          cleanup.episode_id);
      result.time.sim_call_ms += absl::ToDoubleMilliseconds(absl::Now() - t0);
      if (!s.ok()) return Named("embert-sim", s);
      req.set_action(out.action());
      rec.action = out.action_name();
      rec.instruction_index = static_cast<int>(out.instruction_index());
      if (rec.instruction_index < static_cast<int>(result.instructions.size())) {
        rec.instruction = result.instructions[static_cast<size_t>(rec.instruction_index)];
      }
      // the expert interacts through masks too: its target's pixels in the front view
      if (IsInteraction(out.action())) *req.mutable_mask() = out.mask();
      if (out.mask().rle_size() >= 2) {
        // box of the mask, for the recording
        const int w = obs.panorama().width() > 0 ? static_cast<int>(obs.panorama().width()) : 300;
        float x1 = 1e9f, y1 = 1e9f, x2 = -1, y2 = -1;
        for (int k = 0; k + 1 < out.mask().rle_size(); k += 2) {
          const uint32_t a = out.mask().rle(k), b = a + out.mask().rle(k + 1) - 1;
          y1 = std::min(y1, static_cast<float>(a / w));
          y2 = std::max(y2, static_cast<float>(b / w) + 1);
          const bool one_row = a / w == b / w;
          x1 = std::min(x1, one_row ? static_cast<float>(a % w) : 0.0f);
          x2 = std::max(x2, one_row ? static_cast<float>(b % w) + 1 : static_cast<float>(w));
        }
        rec.view = 0;
        rec.box = {x1, y1, x2, y2};
      }
    }
    rec.interaction = IsInteraction(req.action());
    if (rec.action.empty()) rec.action = v1::Action_Name(req.action());
    {
      req.set_step(static_cast<uint32_t>(i));  // a retry could not apply the action twice
      absl::Time t0 = absl::Now();
      grpc::Status s = CallWithRetries(
          ep.retry, ep.rpc_timeout,
          [&](grpc::ClientContext* ctx) {
            act.Clear();
            return ep.sim->Act(ctx, req, &act);
          },
          &result.retries, cleanup.episode_id);
      result.time.sim_call_ms += absl::ToDoubleMilliseconds(absl::Now() - t0);
      if (!s.ok()) return Named("embert-sim", s);
    }
    AddTiming(act.timing(), &result.time);
    rec.success = act.result().success();
    if (!rec.success) {
      const std::string reason = FailureReasonName(act.result().failure_reason());
      rec.failure = absl::StrCat(reason, ": ", act.result().error_message());
      ++result.failed_actions[absl::StrCat(rec.action, " ", reason)];
    }
    rec.target = act.target_object_id();
    if (on_step) on_step(rec);
    result.trajectory.push_back(std::move(rec));
    if (act.done()) break;
    // the next step tells the agent what happened to this one
    *step.mutable_last_action_result() = act.result();
    obs = std::move(*act.mutable_observation());
  }
  result.acts = static_cast<int>(result.trajectory.size());
  const v1::EpisodeMetrics& m = act.metrics();
  result.success = m.success();
  result.gc_met = static_cast<int>(m.goal_conditions_met());
  result.gc_total = static_cast<int>(m.goal_conditions_total());
  result.steps = static_cast<int>(m.path_length());
  result.expert_steps = static_cast<int>(m.expert_length());
  result.failures = static_cast<int>(act.observation().failures());
  result.plw_success = m.path_weighted_success();
  result.plw_gc = m.path_weighted_gc();
  switch (act.end_reason()) {
    case v1::END_REASON_STOP:
      result.end_reason = "stop";
      break;
    case v1::END_REASON_MAX_STEPS:
      result.end_reason = "max_steps";
      break;
    case v1::END_REASON_MAX_FAILURES:
      result.end_reason = "max_failures";
      break;
    default:
      result.end_reason = "unknown";
      break;
  }
  return result;
}

}  // namespace embert::client
