"""The channel both clients share: address, TLS, the bearer token, deadlines, and the error type
every failed call raises."""
import os
import secrets
import time
from dataclasses import dataclass

import grpc

DEFAULT_SERVER_ADDRESS = "127.0.0.1:50051"  # embertd's own default listen address
DEFAULT_SIM_ADDRESS = "127.0.0.1:50061"  # embert-sim serve's
MAX_MESSAGE_BYTES = 64 << 20  # observations with PNG frames are large
# the request metadata that carries a call's session or episode id, so that a layer-7 balancer
# keeps all of one session's calls on one replica (docs/api.md, "Session key")
SESSION_KEY_METADATA = "x-embert-session"


def new_session_id():
    """A session or episode id for a creation to propose: 32 lower-case hex digits, 128 random
    bits, as the daemons draw their own."""
    return secrets.token_hex(16)


class ServiceError(Exception):
    """A call that failed: `service` ("embertd", "embert-sim"), `method`, the gRPC `code` and the
    server's `details` (which name the field, value and limit for INVALID_ARGUMENT)."""

    def __init__(self, service, method, code, details):
        self.service, self.method, self.code, self.details = service, method, code, details
        if code in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED):
            what = f"{service} is unreachable or went away"
        else:
            what = service
        super().__init__(f"{what}: {method}: {code.name}: {details}")


@dataclass
class RetryPolicy:
    """How Step retries a call that ended UNAVAILABLE or DEADLINE_EXCEEDED: up to `attempts`
    calls in all, waiting initial_backoff_s, then `multiplier` times longer each time, at most
    max_backoff_s."""
    attempts: int = 4
    initial_backoff_s: float = 0.1
    max_backoff_s: float = 2.0
    multiplier: float = 2.0

    def validate(self):
        if not 1 <= self.attempts <= 100:
            raise ValueError(f"retry.attempts = {self.attempts} is outside [1, 100]")
        if not 0 <= self.initial_backoff_s <= self.max_backoff_s:
            raise ValueError(f"retry.initial_backoff_s = {self.initial_backoff_s} is outside "
                             f"[0, max_backoff_s = {self.max_backoff_s}]")
        if self.multiplier < 1:
            raise ValueError(f"retry.multiplier = {self.multiplier} is below 1")

    def backoff_s(self, retry):
        """The wait before retry number `retry` (1-based)."""
        return min(self.max_backoff_s, self.initial_backoff_s * self.multiplier ** (retry - 1))


RETRYABLE = (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED)


def _check_address(address):
    # as the C++ client: unix:/path, host:port, [v6]:port or a target URI
    is_unix = address.startswith("unix:")
    if (len(address) <= 5) if is_unix else ("://" not in address and ":" not in address):
        raise ValueError(f"address = {address!r} is neither host:port nor unix:/path")


def _read(option, path):
    if path is None:
        return None
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        raise ValueError(f"{option} = {path!r} cannot be read: {e.strerror}") from None


class Channel:
    """One gRPC channel to one daemon. `address` None means the environment variable `env`, else
    `default`. TLS when any of tls_ca (PEM roots; None: the system's), tls_cert and tls_key
    (PEM client certificate and key, both or neither) is given. `token` (None: $EMBERT_TOKEN)
    goes as `authorization: Bearer TOKEN` metadata on every call. `timeout` is each call's
    deadline in seconds."""

    def __init__(self, service, address, env, default, tls_ca, tls_cert, tls_key, token, timeout):
        self.service = service
        self.address = address if address is not None else (os.environ.get(env) or default)
        _check_address(self.address)
        if not timeout > 0:
            raise ValueError(f"timeout = {timeout} must be above 0 seconds")
        self.timeout = timeout
        if token is None:
            token = os.environ.get("EMBERT_TOKEN") or None
        if token is not None and not (token and token.isascii() and token.isprintable()
                                      and " " not in token):
            raise ValueError("token must be 1 or more printable ASCII characters without spaces")
        self.metadata = (("authorization", f"Bearer {token}"),) if token else ()
        if (tls_cert is None) != (tls_key is None):
            raise ValueError(f"tls_cert = {tls_cert!r} and tls_key = {tls_key!r}: give both or neither")
        options = [("grpc.max_receive_message_length", MAX_MESSAGE_BYTES),
                   ("grpc.max_send_message_length", MAX_MESSAGE_BYTES),
                   # a full-size panorama (~0.75 MB) fits the first flow-control window
                   ("grpc.http2.lookahead_bytes", 4 << 20)]
        self.tls = tls_ca is not None or tls_cert is not None
        if self.tls:
            creds = grpc.ssl_channel_credentials(root_certificates=_read("tls_ca", tls_ca),
                                                 private_key=_read("tls_key", tls_key),
                                                 certificate_chain=_read("tls_cert", tls_cert))
            self.channel = grpc.secure_channel(self.address, creds, options)
        else:
            self.channel = grpc.insecure_channel(self.address, options)

    def call(self, stub_method, name, request, timeout=None, key=None):
        """One call; ServiceError when it fails. key: the session or episode id the call is about,
        sent as x-embert-session metadata."""
        metadata = self.metadata + ((SESSION_KEY_METADATA, key),) if key else self.metadata
        try:
            return stub_method(request, timeout=timeout or self.timeout, metadata=metadata)
        except grpc.RpcError as e:
            raise ServiceError(self.service, name, e.code(), e.details()) from None

    def call_with_retry(self, stub_method, name, request, retry, timeout=None, key=None):
        """As call, retrying UNAVAILABLE and DEADLINE_EXCEEDED under `retry` (a RetryPolicy).
        Only for calls that are safe to repeat."""
        for attempt in range(1, retry.attempts + 1):
            try:
                return self.call(stub_method, name, request, timeout, key)
            except ServiceError as e:
                if e.code not in RETRYABLE or attempt == retry.attempts:
                    raise
                time.sleep(retry.backoff_s(attempt))
        raise AssertionError("unreachable")

    def wait_ready(self, timeout):
        """Waits until the channel connects; ServiceError(UNAVAILABLE) naming the address after
        `timeout` seconds."""
        try:
            grpc.channel_ready_future(self.channel).result(timeout=timeout)
        except grpc.FutureTimeoutError:
            raise ServiceError(self.service, "connect", grpc.StatusCode.UNAVAILABLE,
                               f"cannot connect to {self.address!r} within {timeout} s") from None

    def health(self, service):
        """The health service's status of `service` ("" for the whole server), e.g. "SERVING"."""
        from ._proto.grpc.health.v1 import health_pb2, health_pb2_grpc
        reply = self.call(health_pb2_grpc.HealthStub(self.channel).Check, "Health.Check",
                          health_pb2.HealthCheckRequest(service=service))
        return health_pb2.HealthCheckResponse.ServingStatus.Name(reply.status)

    def close(self):
        self.channel.close()
