"""AgentClient: embertd's Agent service (proto/embert/v1/agent.proto, docs/api.md)."""
from ._channel import DEFAULT_SERVER_ADDRESS, Channel, RetryPolicy, new_session_id
from ._proto.embert.v1 import agent_pb2, agent_pb2_grpc


class AgentSession:
    """One open session. step() sends the index the step will have (StepRequest.step), so a
    retried step is answered with the stored response instead of being applied twice."""

    def __init__(self, client, created):
        self.client = client
        self.id = created.session_id
        self.instructions = list(created.instructions)  # the appended "stop." included
        self.idle_timeout_s = created.idle_timeout_s
        self.steps = 0  # steps applied so far: the next step's index

    def step(self, panorama, last_action_result=None, include_tensors=False, timeout=None):
        """The next step: a StepResponse. last_action_result (an ActionResult) says what happened
        to the previous step's action; None on the first step."""
        out = self.client.step(self.id, panorama, last_action_result, step=self.steps,
                               include_tensors=include_tensors, timeout=timeout)
        self.steps = out.step + 1
        return out

    def info(self):
        return self.client.session_info(self.id)

    def close(self):
        """Frees the session: the CloseSessionResponse (steps taken)."""
        return self.client.close_session(self.id)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class AgentClient:
    """embertd's Agent service. address: "host:port", "unix:/path" or a gRPC target; None means
    $EMBERT_SERVER, else 127.0.0.1:50051. tls_ca, tls_cert, tls_key: PEM files (TLS when any is
    given). token: sent as "authorization: Bearer TOKEN" on every call; None means
    $EMBERT_TOKEN. timeout: each call's deadline in seconds. retry: how Step retries
    UNAVAILABLE and DEADLINE_EXCEEDED (RetryPolicy). Failed calls raise ServiceError; bad
    arguments ValueError. Thread-safe: calls may come from several threads."""

    def __init__(self, address=None, *, tls_ca=None, tls_cert=None, tls_key=None, token=None,
                 timeout=60.0, retry=None):
        self.retry = retry if retry is not None else RetryPolicy()
        self.retry.validate()
        self._channel = Channel("embertd", address, "EMBERT_SERVER", DEFAULT_SERVER_ADDRESS,
                                tls_ca, tls_cert, tls_key, token, timeout)
        self.address = self._channel.address
        self._stub = agent_pb2_grpc.AgentStub(self._channel.channel)

    def wait_ready(self, timeout=10.0):
        """Waits for the connection; ServiceError (UNAVAILABLE) after `timeout` seconds."""
        self._channel.wait_ready(timeout)
        return self

    def create_session(self, goal, instructions, policy="", policy_options=None,
                       idle_timeout_s=0):
        """Opens a session for the task's language: an AgentSession. policy: a preset name ("" =
        the server's default); policy_options: {"RULE": "on"|"off", "RULE.OPTION": value}. The
        client proposes the session's id, so that a balancer hashing on it places the session
        where its later calls go."""
        if isinstance(instructions, str):
            raise ValueError("instructions must be a list of strings, not one string")
        options = agent_pb2.SessionOptions(
            policy=policy, idle_timeout_s=idle_timeout_s,
            policy_options={k: str(v) for k, v in (policy_options or {}).items()})
        request = agent_pb2.CreateSessionRequest(session_id=new_session_id(), goal=goal,
                                                 instructions=list(instructions), options=options)
        created = self._channel.call(self._stub.CreateSession, "CreateSession", request,
                                     key=request.session_id)
        return AgentSession(self, created)

    def step(self, session_id, panorama, last_action_result=None, step=None,
             include_tensors=False, timeout=None):
        """One Step: a StepResponse. step: the 0-based index the step will have; with it the call
        is retried under self.retry (a retry of an applied step returns its stored response),
        without it it is sent once and unchecked."""
        request = agent_pb2.StepRequest(session_id=session_id, panorama=panorama,
                                        include_tensors=include_tensors)
        if last_action_result is not None:
            request.last_action_result.CopyFrom(last_action_result)
        if step is None:
            return self._channel.call(self._stub.Step, "Step", request, timeout, key=session_id)
        if not 0 <= step < 2**32:
            raise ValueError(f"step = {step} is outside [0, 2^32)")
        request.step = step
        return self._channel.call_with_retry(self._stub.Step, "Step", request, self.retry, timeout,
                                             key=session_id)

    def close_session(self, session_id):
        return self._channel.call(self._stub.CloseSession, "CloseSession",
                                  agent_pb2.CloseSessionRequest(session_id=session_id),
                                  key=session_id)

    def session_info(self, session_id):
        """SessionInfo: steps, instruction index, age, idle time, memory."""
        return self._channel.call(self._stub.GetSession, "GetSession",
                                  agent_pb2.GetSessionRequest(session_id=session_id),
                                  key=session_id)

    def model_info(self):
        """ModelInfo: the model's configuration and the server's limits."""
        return self._channel.call(self._stub.GetModelInfo, "GetModelInfo",
                                  agent_pb2.GetModelInfoRequest())

    def stats(self):
        """ServerStats: counters and latency percentiles since start-up."""
        return self._channel.call(self._stub.GetStats, "GetStats", agent_pb2.GetStatsRequest())

    def health(self, service=""):
        """The health service's status of the server: "SERVING", or "NOT_SERVING" while it shuts
        down. embertd registers no per-service names (another is NOT_FOUND)."""
        return self._channel.health(service)

    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

