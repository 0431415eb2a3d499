"""SimulatorClient: embert-sim's Simulator service (proto/embert/v1/sim.proto, docs/api.md)."""
from ._channel import DEFAULT_SIM_ADDRESS, Channel, new_session_id
from ._proto.embert.v1 import common_pb2, sim_pb2, sim_pb2_grpc
from .actions import parse_action


def task_ref(task):
    """A TaskRef from an ALFRED ref "<split>/<task folder>/<trial folder>" or
    "generated/<split>/<seed>[/<task_type>]" (the `embert run --task` forms); a TaskRef passes."""
    if isinstance(task, sim_pb2.TaskRef):
        return task
    if not isinstance(task, str) or not task:
        raise ValueError(f"task = {task!r} is neither an ALFRED ref nor generated/<split>/<seed>")
    if not task.startswith("generated/"):
        return sim_pb2.TaskRef(alfred=task)
    parts = task.split("/")
    if len(parts) not in (3, 4) or not parts[2].isdigit() or int(parts[2]) >= 2**64:
        raise ValueError(f"task = {task!r} is not generated/<split>/<seed>[/<task_type>]")
    return sim_pb2.TaskRef(generated=sim_pb2.GeneratedTaskSpec(
        split=parts[1], seed=int(parts[2]), task_type=parts[3] if len(parts) == 4 else ""))


class SimulatorClient:
    """embert-sim's Simulator service. address: None means $EMBERT_SIM, else 127.0.0.1:50061;
    tls_ca, tls_cert, tls_key, token and timeout as AgentClient's. Failed calls raise
    ServiceError; bad arguments ValueError. Thread-safe."""

    def __init__(self, address=None, *, tls_ca=None, tls_cert=None, tls_key=None, token=None,
                 timeout=60.0):
        self._channel = Channel("embert-sim", address, "EMBERT_SIM", DEFAULT_SIM_ADDRESS,
                                tls_ca, tls_cert, tls_key, token, timeout)
        self.address = self._channel.address
        self._stub = sim_pb2_grpc.SimulatorStub(self._channel.channel)

    def wait_ready(self, timeout=10.0):
        """Waits for the connection; ServiceError (UNAVAILABLE) after `timeout` seconds."""
        self._channel.wait_ready(timeout)
        return self

    def list_tasks(self, split, task_type="", offset=0, limit=0, seed=0):
        """ListTasksResponse: the tasks of an ALFRED split ("valid_seen") or of
        "generated/<split>" (paged by seed)."""
        return self._channel.call(self._stub.ListTasks, "ListTasks", sim_pb2.ListTasksRequest(
            split=split, task_type=task_type, offset=offset, limit=limit, seed=seed))

    def create_episode(self, task, annotation=0, max_steps=0, max_failures=0, idle_timeout_s=0,
                       include_labels=False, include_frames=False):
        """Opens an episode of `task` (see task_ref): CreateEpisodeResponse with the episode id,
        the language and the first observation. 0 limits mean the server's defaults. The client
        proposes the episode's id, so that a balancer places it where its later calls go."""
        request = sim_pb2.CreateEpisodeRequest(
            episode_id=new_session_id(), task=task_ref(task), annotation=annotation,
            include_frames=include_frames,
            options=sim_pb2.EpisodeOptions(max_steps=max_steps, max_failures=max_failures,
                                           idle_timeout_s=idle_timeout_s,
                                           include_labels=include_labels))
        return self._channel.call(self._stub.CreateEpisode, "CreateEpisode", request,
                                  key=request.episode_id)

    def observe(self, episode_id, include_frames=False):
        """The current Observation again."""
        return self._channel.call(self._stub.GetObservation, "GetObservation",
                                  sim_pb2.GetObservationRequest(episode_id=episode_id,
                                                                include_frames=include_frames),
                                  key=episode_id)

    def act(self, episode_id, action, mask=None, object_id="", include_frames=False):
        """Executes one action (a name such as "PickupObject", or an Action number):
        ActResponse. Interactions need a target: `mask` (a Mask over the front view, e.g. the
        chosen detection's) or `object_id` (the simulator's instance id; wins over the mask)."""
        request = sim_pb2.ActRequest(episode_id=episode_id, action=parse_action(action),
                                     object_id=object_id, include_frames=include_frames)
        if mask is not None:
            if not isinstance(mask, common_pb2.Mask):
                raise ValueError(f"mask is a {type(mask).__name__}, not an embert.v1.Mask")
            request.mask.CopyFrom(mask)
        return self._channel.call(self._stub.Act, "Act", request, key=episode_id)

    def expert_action(self, episode_id):
        """GetExpertActionResponse: the corrective expert's next action, its target's id and
        mask."""
        return self._channel.call(self._stub.GetExpertAction, "GetExpertAction",
                                  sim_pb2.GetExpertActionRequest(episode_id=episode_id),
                                  key=episode_id)

    def close_episode(self, episode_id):
        """Frees the episode: CloseEpisodeResponse (steps, metrics as if it ended now)."""
        return self._channel.call(self._stub.CloseEpisode, "CloseEpisode",
                                  sim_pb2.CloseEpisodeRequest(episode_id=episode_id),
                                  key=episode_id)

    def health(self, service=""):
        """The health service's status of the server, as AgentClient.health."""
        return self._channel.health(service)

    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
