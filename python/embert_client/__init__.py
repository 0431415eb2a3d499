"""Python clients of the EmBERT services (docs/python.md).

AgentClient     embertd's Agent service: sessions and steps
SimulatorClient embert-sim's Simulator service: tasks, episodes, actions, the expert
SimEnv          embert-sim as a Gym-style environment: reset(task), step(action, object)
run_episode     one episode between the two daemons, the model (or the expert) choosing

The messages are agent_pb2, common_pb2 and sim_pb2 (package embert.v1), generated from
proto/embert/v1 when the package is built."""
from ._channel import DEFAULT_SERVER_ADDRESS, DEFAULT_SIM_ADDRESS, RetryPolicy, ServiceError
from ._proto.embert.v1 import agent_pb2, common_pb2, sim_pb2
from .actions import ACTION_NAMES, action_name, failure_reason_name, parse_action
from .agent import AgentClient, AgentSession
from .env import SimEnv
from .episode import EpisodeResult, StepRecord, fit_panorama, run_episode
from .simulator import SimulatorClient, task_ref

__version__ = "0.2.0"
__all__ = [
    "AgentClient", "AgentSession", "SimulatorClient", "SimEnv", "run_episode", "EpisodeResult",
    "StepRecord", "fit_panorama", "task_ref", "RetryPolicy", "ServiceError", "ACTION_NAMES",
    "action_name", "parse_action", "failure_reason_name", "agent_pb2", "common_pb2", "sim_pb2",
    "DEFAULT_SERVER_ADDRESS", "DEFAULT_SIM_ADDRESS",
]
