"""Python stubs for the project's gRPC services, generated at test time with Debian's protoc and
grpc_python_plugin (protobuf-compiler, protobuf-compiler-grpc: the protoc the C++ build uses, which
reads proto3 `optional`; python3-grpc-tools' bundled one is too old for it). The Python tests of
embertd and embert-sim share this."""
import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def generate_stubs(out_dir, service_proto):
    """Writes common.proto's, `service_proto`'s ("embert/v1/agent.proto" or
    "embert/v1/sim.proto") and the health service's modules into `out_dir` and puts it on
    sys.path."""
    protoc = shutil.which("protoc")
    plugin = shutil.which("grpc_python_plugin")
    if protoc is None or plugin is None:
        raise RuntimeError("protoc and grpc_python_plugin are needed (scripts/setup installs them)")
    sources = [
        (os.path.join(ROOT, "proto"), "embert/v1/common.proto"),
        (os.path.join(ROOT, "proto"), service_proto),
        # top-level module health_pb2: a grpc.health package would clash with grpcio's
        (os.path.join(ROOT, "proto", "grpc", "health", "v1"), "health.proto"),
    ]
    for path, proto in sources:
        run = subprocess.run([protoc, f"-I{path}", f"--python_out={out_dir}", f"--grpc_python_out={out_dir}",
                              f"--plugin=protoc-gen-grpc_python={plugin}", os.path.join(path, proto)],
                             capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"protoc failed on {proto}: {run.stderr}")
    sys.path.insert(0, out_dir)
