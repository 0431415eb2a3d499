"""One episode between embert-sim and embertd, as `embert run` drives it
(client/src/episode_runner.cc): the simulator's observation goes to Step, the step's action goes
to Act with the mask of the front-view detection the agent chose, and the action's result goes
back to the next Step as last_action_result."""
from dataclasses import dataclass, field
import itertools
from typing import List

from ._channel import ServiceError
from ._proto.embert.v1 import common_pb2, sim_pb2
from .actions import action_name, failure_reason_name, is_interaction

SIM_FEATURE_DIM = 256  # embert-sim's perception features per detection


@dataclass
class StepRecord:
    """One Act of the episode (the final Stop included)."""
    step: int
    action: str                    # "PickupObject"
    instruction_index: int = 0     # the instruction the agent followed
    instruction: str = ""
    view: int = -1                 # the chosen detection (model agent), -1 if none
    detection: int = -1
    object_prob: float = 0.0
    revisions: List[str] = field(default_factory=list)  # "rule:detail", in order
    success: bool = False
    failure: str = ""              # "reason: message" when the action failed
    target: str = ""               # the object the simulator resolved


@dataclass
class EpisodeResult:
    task: str
    goal: str
    instructions: List[str]
    success: bool
    goal_conditions_met: int
    goal_conditions_total: int
    steps: int            # path length: steps taken, failed ones included, Stop excluded
    expert_steps: int     # L*
    failures: int
    end_reason: str       # "stop", "max_steps", "max_failures"
    path_weighted_success: float
    path_weighted_gc: float
    trajectory: List[StepRecord]


def fit_panorama(panorama, objects_per_view):
    """The panorama as embertd takes it: the detections past the model's per-view limits dropped
    (they come largest first, so the largest are kept), and the frames and ground-truth labels
    cleared (embertd reads neither). Changes `panorama` in place and returns it."""
    for v, view in enumerate(panorama.views[:4]):
        view.ClearField("png")
        keep = objects_per_view[v] if v < len(objects_per_view) else 0
        del view.detections[keep:]
        for d in view.detections:
            d.ClearField("label")
    return panorama


def check_model(info):
    """The model's objects_per_view; ValueError when its visual_feature_dim is not the
    simulator's perception size."""
    if info.visual_feature_dim != SIM_FEATURE_DIM:
        raise ValueError(f"embertd's model ({info.model_dir}) has visual_feature_dim "
                         f"{info.visual_feature_dim} but embert-sim's perception gives "
                         f"{SIM_FEATURE_DIM}-float features")
    return list(info.objects_per_view)


def run_episode(sim, agent, task, annotation=0, policy="", policy_options=None, max_steps=0,
                max_failures=0, on_step=None):
    """Runs one episode of `task` to its end: an EpisodeResult. sim: a SimulatorClient; agent: an
    AgentClient (the model picks every action), or None for the simulator's expert. policy and
    policy_options: the session's (SessionOptions). on_step(StepRecord) is called after each Act.
    The episode and the session are closed also when a call fails (ServiceError)."""
    objects_per_view = check_model(agent.model_info()) if agent is not None else None
    episode = sim.create_episode(task, annotation, max_steps=max_steps, max_failures=max_failures)
    session = None
    try:
        if agent is not None:
            session = agent.create_session(episode.goal, list(episode.instructions), policy=policy,
                                           policy_options=policy_options)
        obs = episode.observation
        last_result = None
        trajectory = []
        for i in itertools.count():
            if session is not None:
                rec, action, mask = _model_choice(session, obs, last_result, objects_per_view, i)
            else:
                rec, action, mask = _expert_choice(sim, episode, i)
            out = sim.act(episode.episode_id, action, mask=mask)
            rec.success = out.result.success
            if not rec.success:
                rec.failure = (f"{failure_reason_name(out.result.failure_reason)}: "
                               f"{out.result.error_message}")
            rec.target = out.target_object_id
            trajectory.append(rec)
            if on_step is not None:
                on_step(rec)
            if out.done:
                break
            # the next step tells the agent what happened to this one
            last_result = out.result
            obs = out.observation
        m = out.metrics
        return EpisodeResult(
            task=task if isinstance(task, str) else str(task), goal=episode.goal,
            instructions=list(episode.instructions), success=m.success,
            goal_conditions_met=m.goal_conditions_met,
            goal_conditions_total=m.goal_conditions_total, steps=m.path_length,
            expert_steps=m.expert_length, failures=out.observation.failures,
            end_reason=sim_pb2.EndReason.Name(out.end_reason)[len("END_REASON_"):].lower(),
            path_weighted_success=m.path_weighted_success, path_weighted_gc=m.path_weighted_gc,
            trajectory=trajectory)
    finally:
        _close_quietly(sim.close_episode, episode.episode_id)
        if session is not None:
            _close_quietly(agent.close_session, session.id)


def _model_choice(session, obs, last_result, objects_per_view, i):
    panorama = fit_panorama(obs.panorama, objects_per_view)
    out = session.step(panorama, last_result)
    # a model action the enum lacks ends the episode
    action = out.action if out.action != common_pb2.ACTION_UNSPECIFIED else common_pb2.ACTION_STOP
    rec = StepRecord(step=i, action=out.action_name or action_name(action),
                     instruction_index=out.instruction_index, instruction=out.instruction,
                     revisions=[f"{r.rule}:{r.detail}" for r in out.revisions])
    mask = None
    if is_interaction(action) and out.HasField("object"):
        rec.view, rec.detection, rec.object_prob = (out.object.view, out.object.detection,
                                                    out.object.prob)
        front = panorama.views[0].detections
        if rec.view == 0 and rec.detection < len(front):
            mask = front[rec.detection].mask
    return rec, action, mask


def _expert_choice(sim, episode, i):
    out = sim.expert_action(episode.episode_id)
    instructions = episode.instructions
    rec = StepRecord(step=i, action=out.action_name or action_name(out.action),
                     instruction_index=out.instruction_index,
                     instruction=(instructions[out.instruction_index]
                                  if out.instruction_index < len(instructions) else ""))
    # the expert interacts through masks too: its target's pixels in the front view
    mask = out.mask if is_interaction(out.action) else None
    return rec, out.action, mask


def _close_quietly(close, ident):
    # best effort, as the C++ client's: an error of the episode itself is the one to raise
    try:
        close(ident)
    except ServiceError:
        pass
