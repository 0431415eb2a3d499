"""embertd from Python: stubs generated from proto/embert/v1 with protoc at
test time, then a session is created, stepped, inspected and closed, and the
health and reflection services are checked."""
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import grpc

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))
sys.path.insert(0, os.path.join(ROOT, "tests"))
from grpc_stubs import generate_stubs  # noqa: E402


class PythonClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        generate_stubs(cls.tmp.name, "embert/v1/agent.proto")
        model_dir = os.path.join(cls.tmp.name, "model")
        subprocess.run([os.path.join(ROOT, "scripts", "make-random-model"), model_dir,
                        "--size", "tiny", "--seed", "1"], check=True, capture_output=True)
        cls.sock = os.path.join(cls.tmp.name, "embertd.sock")
        ready = os.path.join(cls.tmp.name, "ready")
        cls.log = open(os.path.join(cls.tmp.name, "embertd.log"), "w+")
        cls.server = subprocess.Popen(
            [os.path.join(BUILD, "bin", "embertd"), "--model-dir", model_dir, "--threads", "1",
             "--listen", "unix:" + cls.sock, "--ready-file", ready],
            stdout=cls.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 20
        while not os.path.exists(ready):
            if cls.server.poll() is not None or time.time() > deadline:
                cls.log.seek(0)
                raise RuntimeError("embertd did not start: " + cls.log.read())
            time.sleep(0.02)
        cls.channel = grpc.insecure_channel("unix:" + cls.sock)

    @classmethod
    def tearDownClass(cls):
        cls.channel.close()
        if cls.server.poll() is None:
            cls.server.kill()
            cls.server.wait()
        cls.log.close()
        cls.tmp.cleanup()

    def test_session_round_trip(self):
        from embert.v1 import agent_pb2, agent_pb2_grpc, common_pb2
        agent = agent_pb2_grpc.AgentStub(self.channel)
        info = agent.GetModelInfo(agent_pb2.GetModelInfoRequest())
        self.assertEqual(info.actions[-1], "Stop")

        created = agent.CreateSession(agent_pb2.CreateSessionRequest(
            goal="Put a washed apple in the fridge.",
            instructions=["Turn left and walk to the sink.", "Pick up the apple."]))
        self.assertEqual(len(created.session_id), 32)
        self.assertEqual(list(created.instructions)[-1], "stop.")

        rng = random.Random(0)

        def panorama():
            views = []
            for limit in info.objects_per_view:
                dets = []
                for _ in range(rng.randint(1, limit)):
                    x1, x2 = sorted(rng.uniform(0, info.image_width) for _ in range(2))
                    y1, y2 = sorted(rng.uniform(0, info.image_height) for _ in range(2))
                    dets.append(common_pb2.Detection(
                        box=common_pb2.Box(x1=x1, y1=y1, x2=x2, y2=y2), score=rng.random(),
                        features=[rng.random() for _ in range(info.visual_feature_dim)]))
                views.append(common_pb2.PanoramaView(detections=dets))
            return common_pb2.Panorama(views=views, agent_yaw_deg=90, camera_horizon_deg=30)

        last = None
        for t in range(3):
            request = agent_pb2.StepRequest(session_id=created.session_id, panorama=panorama())
            if last is not None:
                request.last_action_result.action = last.action
                request.last_action_result.success = True
            last = agent.Step(request)
            self.assertEqual(last.step, t)
            self.assertEqual(len(last.action_probs), len(info.actions))
            self.assertAlmostEqual(sum(last.action_probs), 1.0, places=4)
            self.assertEqual(last.action_name, info.actions[list(last.action_probs).index(
                max(last.action_probs))])
            self.assertEqual(len(last.revisions), 0)  # successes: the network's own choices

        # a field out of range is refused with a message naming it
        bad = agent_pb2.StepRequest(session_id=created.session_id, panorama=panorama())
        bad.panorama.views[0].detections[0].score = 2.0
        with self.assertRaises(grpc.RpcError) as err:
            agent.Step(bad)
        self.assertEqual(err.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("panorama.views[0].detections[0].score = 2", err.exception.details())

        session = agent.GetSession(agent_pb2.GetSessionRequest(session_id=created.session_id))
        self.assertEqual(session.steps, 3)
        closed = agent.CloseSession(agent_pb2.CloseSessionRequest(session_id=created.session_id))
        self.assertEqual(closed.steps, 3)
        with self.assertRaises(grpc.RpcError) as err:
            agent.GetSession(agent_pb2.GetSessionRequest(session_id=created.session_id))
        self.assertEqual(err.exception.code(), grpc.StatusCode.NOT_FOUND)

        stats = agent.GetStats(agent_pb2.GetStatsRequest())
        self.assertGreaterEqual(stats.steps, 3)
        self.assertGreater(stats.step_latency.p50_ms, 0)

    def test_health_serving(self):
        import health_pb2
        import health_pb2_grpc
        health = health_pb2_grpc.HealthStub(self.channel)
        reply = health.Check(health_pb2.HealthCheckRequest(service=""))
        self.assertEqual(reply.status, health_pb2.HealthCheckResponse.SERVING)

    def test_reflection_lists_the_agent_service(self):
        # ServerReflectionRequest{list_services: "*"} encoded by hand (field 7)
        call = self.channel.stream_stream(
            "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
            request_serializer=None, response_deserializer=None)
        replies = list(call(iter([b"\x3a\x01*"])))
        self.assertEqual(len(replies), 1)
        self.assertIn(b"embert.v1.Agent", replies[0])
        self.assertIn(b"grpc.health.v1.Health", replies[0])

    def test_zz_sigterm_exits_zero(self):
        # an idle open channel would hold shutdown for gRPC's graceful GOAWAY
        self.channel.close()
        self.server.send_signal(signal.SIGTERM)
        self.assertEqual(self.server.wait(timeout=30), 0)


if __name__ == "__main__":
    unittest.main()
