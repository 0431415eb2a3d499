"""SimEnv: embert-sim as a Gym-style environment, for agents written in Python."""
import grpc

from ._channel import ServiceError
from ._proto.embert.v1 import common_pb2
from .actions import action_name, failure_reason_name, is_interaction, parse_action
from .simulator import SimulatorClient


class SimEnv:
    """One episode at a time on embert-sim.

        env = SimEnv(address)
        obs = env.reset(task)                       # an embert.v1.Observation
        obs, reward, done, info = env.step("PickupObject", 3)

    reward: the goal conditions newly met by the step as a fraction of all of them (negative
    when one is undone), plus 1 when the episode ends in success; so an episode's rewards sum to
    its final goal-condition share, plus 1 on success. Counting starts at 0 at reset.

    address and the keyword options (tls_ca, tls_cert, tls_key, token, timeout) are
    SimulatorClient's; max_steps, max_failures (0: the simulator's 1000 and 10),
    include_labels and include_frames are the episodes' options. Not thread-safe."""

    def __init__(self, address=None, *, max_steps=0, max_failures=0, include_labels=False,
                 include_frames=False, **channel_options):
        self.sim = SimulatorClient(address, **channel_options)
        self.max_steps, self.max_failures = max_steps, max_failures
        self.include_labels, self.include_frames = include_labels, include_frames
        self.episode = None  # the CreateEpisodeResponse of the current episode
        self.observation = None
        self.done = True
        self._met = 0

    @property
    def goal(self):
        return self.episode.goal if self.episode else None

    @property
    def instructions(self):
        return list(self.episode.instructions) if self.episode else None

    def reset(self, task, annotation=0):
        """Closes the current episode, if any, and opens one of `task` ("<split>/<task>/<trial>"
        or "generated/<split>/<seed>[/<task_type>]"): its first Observation. The language is in
        env.goal and env.instructions."""
        self._close_episode()
        self.episode = self.sim.create_episode(task, annotation, max_steps=self.max_steps,
                                               max_failures=self.max_failures,
                                               include_labels=self.include_labels,
                                               include_frames=self.include_frames)
        self.observation = self.episode.observation
        self.done = False
        self._met = 0
        return self.observation

    def step(self, action, object=None):  # noqa: A002 (the interface's name)
        """Executes `action` ("MoveAhead", an ACTION_ name or an Action number) on `object`:
        for an interaction, the index of a detection of the current front view (its mask is
        sent), a Mask, or a simulator object id (str); None for navigation. Returns
        (observation, reward, done, info); info holds the ActionResult ("result"), "success",
        "failure_reason" (snake_case, "" on success), "error_message", "target_object_id",
        "goal_conditions_met", "goal_conditions_total", "end_reason" and, once done, "metrics"
        (EpisodeMetrics). ValueError for an unknown action or object, RuntimeError before
        reset() or after the episode ended."""
        if self.episode is None:
            raise RuntimeError("step() before reset(): no episode is open")
        if self.done:
            raise RuntimeError("the episode is over; reset() opens the next one")
        act = parse_action(action)
        mask, object_id = self._target(act, object)
        out = self.sim.act(self.episode.episode_id, act, mask=mask, object_id=object_id,
                           include_frames=self.include_frames)
        self.observation = out.observation
        self.done = out.done
        total = out.goal_conditions_total
        reward = (out.goal_conditions_met - self._met) / total if total else 0.0
        self._met = out.goal_conditions_met
        if out.done and out.metrics.success:
            reward += 1.0
        info = {
            "result": out.result,
            "success": out.result.success,
            "failure_reason": failure_reason_name(out.result.failure_reason),
            "error_message": out.result.error_message,
            "target_object_id": out.target_object_id,
            "goal_conditions_met": out.goal_conditions_met,
            "goal_conditions_total": total,
            "end_reason": out.end_reason,
        }
        if out.done:
            info["metrics"] = out.metrics
        return self.observation, reward, self.done, info

    def _target(self, act, target):
        if target is None:
            return None, ""
        if not is_interaction(act):
            raise ValueError(f"object = {target!r} given for {action_name(act)}, which takes none")
        if isinstance(target, common_pb2.Mask):
            return target, ""
        if isinstance(target, str):
            return None, target
        if isinstance(target, int) and not isinstance(target, bool):
            front = self.observation.panorama.views[0].detections
            if not 0 <= target < len(front):
                raise ValueError(f"object = {target} is outside the front view's "
                                 f"{len(front)} detections [0, {len(front)})")
            return front[target].mask, ""
        raise ValueError(f"object = {target!r} is neither a front-view detection index, a Mask "
                         f"nor an object id")

    def expert_action(self):
        """The simulator's expert's next action for the current state (GetExpertActionResponse)."""
        if self.episode is None:
            raise RuntimeError("expert_action() before reset(): no episode is open")
        return self.sim.expert_action(self.episode.episode_id)

    def _close_episode(self):
        if self.episode is not None:
            episode, self.episode = self.episode, None
            try:
                self.sim.close_episode(episode.episode_id)
            except ServiceError as e:
                if e.code != grpc.StatusCode.NOT_FOUND:  # expired: nothing left to free
                    raise

    def close(self):
        """Closes the episode and the channel."""
        try:
            self._close_episode()
        finally:
            self.sim.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
