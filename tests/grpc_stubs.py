"""Python stubs for the project's gRPC services, generated with grpc_tools at test time (the
Python tests of embertd and embert-sim share this)."""
import os
import sys

from grpc_tools import protoc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def generate_stubs(out_dir, service_proto):
    """Writes common.proto's, `service_proto`'s ("embert/v1/agent.proto" or
    "embert/v1/sim.proto") and the health service's modules into `out_dir` and puts it on
    sys.path."""
    include = os.path.join(os.path.dirname(protoc.__file__), "_proto")
    sources = [
        (os.path.join(ROOT, "proto"), "embert/v1/common.proto"),
        (os.path.join(ROOT, "proto"), service_proto),
        # top-level module health_pb2: a grpc.health package would clash with grpcio's
        (os.path.join(ROOT, "proto", "grpc", "health", "v1"), "health.proto"),
    ]
    for path, proto in sources:
        rc = protoc.main(["protoc", f"-I{path}", f"-I{include}", f"--python_out={out_dir}",
                          f"--grpc_python_out={out_dir}", os.path.join(path, proto)])
        if rc != 0:
            raise RuntimeError(f"protoc failed on {proto}")
    sys.path.insert(0, out_dir)
