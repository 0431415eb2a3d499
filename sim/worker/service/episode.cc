#include "service/episode.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "embert/rpc/quoted_value.h"

namespace embert::sim_worker {

absl::StatusOr<std::unique_ptr<Episode>> Episode::Create(sim::ReplayEpisode task, EpisodeLimits limits) {
  sim::EpisodeOptions options;
  options.max_steps = limits.max_steps;
  options.max_failures = limits.max_failures;
  options.expert_length = static_cast<int>(task.expert.size());
  absl::StatusOr<std::unique_ptr<sim::Episode>> ep = sim::Episode::Create(task.scene, task.task, options);
  if (!ep.ok()) return ep.status();
  std::unique_ptr<Episode> e(new Episode());
  e->episode_ = std::move(*ep);
  e->room_ = sim::render::BuildRoomGeometry(e->episode_->world(), task.scene.reachable);
  e->task_ = std::move(task);
  e->limits_ = limits;
  e->path_.push_back(e->episode_->world().agent().cell);
  return e;
}

absl::StatusOr<StepOutcome> Episode::Act(sim::ActionType type, const std::string& object_id,
                                         const sim::PixelMask* mask) {
  if (done()) {
    return absl::FailedPreconditionError(
        absl::StrCat("episode is done (", EndReasonName(end_), ") after ", steps(), " steps"));
  }
  const sim::World& world = episode_->world();
  sim::Action action;
  action.type = type;
  if (sim::IsInteraction(type)) {
    if (!object_id.empty()) {
      action.object = world.FindById(object_id);
      if (action.object == sim::kNoObject) {
        return absl::NotFoundError(
            absl::StrCat("object_id ", rpc::QuotedValue(object_id), " is not in the scene"));
      }
    } else if (mask != nullptr) {
      action.instances = &front_instances_;
      action.mask = mask;
    }
  }
  StepOutcome out;
  const sim::AgentPose before = world.agent();
  sim::StepOutcome step = episode_->Step(action);
  out.result = step.result;
  if (out.result.target != sim::kNoObject) {
    if (const sim::Object* o = world.Get(out.result.target)) {
      out.target_id = o->id;
      out.target_class = sim::ClassName(o->cls);
    }
    if (action.mask != nullptr) {
      // the IoU the rule chose, recomputed for the report
      sim::PixelMask inst = sim::MaskOfObject(front_instances_, out.result.target);
      int64_t inter = 0, uni = 0;
      for (size_t i = 0; i < inst.bits.size() && i < mask->bits.size(); ++i) {
        inter += (inst.bits[i] && mask->bits[i]) ? 1 : 0;
        uni += (inst.bits[i] || mask->bits[i]) ? 1 : 0;
      }
      out.target_iou = uni > 0 ? static_cast<double>(inter) / static_cast<double>(uni) : 0.0;
    }
  }
  if (type != sim::ActionType::kStop) {
    path_.push_back(world.agent().cell);
    carried_.push_back({before, world.agent(), type, out.target_id, out.result.success});
  }
  if (step.done) {
    if (type == sim::ActionType::kStop) {
      end_ = EndReason::kStop;
    } else if (failures() >= limits_.max_failures) {
      end_ = EndReason::kMaxFailures;
    } else {
      end_ = EndReason::kMaxSteps;
    }
  }
  out.done = done();
  out.end_reason = end_;
  return out;
}

absl::StatusOr<sim::CorrectiveExpert::Label> Episode::ExpertAction() {
  if (expert_ == nullptr) {
    absl::StatusOr<std::unique_ptr<sim::CorrectiveExpert>> made = sim::CorrectiveExpert::Create(task_);
    if (!made.ok()) return made.status();
    expert_ = std::move(*made);
  }
  for (const Carried& c : carried_) expert_->Observe(c.before, c.type, c.target_id, c.success, c.after);
  carried_.clear();
  return expert_->Next(world().agent());
}

const std::string& Episode::plan_failure() const {
  static const std::string kNone;
  return expert_ != nullptr ? expert_->first_failure() : kNone;
}

sim::GoalStatus Episode::Goal() const { return episode_->Goal(); }

sim::EpisodeMetrics Episode::Metrics() const { return episode_->Metrics(); }

const char* EndReasonName(EndReason r) {
  switch (r) {
    case EndReason::kStop:
      return "stop";
    case EndReason::kMaxSteps:
      return "max_steps";
    case EndReason::kMaxFailures:
      return "max_failures";
    case EndReason::kNone:
      break;
  }
  return "";
}

}  // namespace embert::sim_worker
