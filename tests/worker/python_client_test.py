"""embert-sim from Python: stubs generated from proto/embert/v1 with protoc
at test time; health, reflection, an expert episode through masks, and a clean
SIGTERM shutdown."""
import os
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
ALFRED = os.environ.get("EMBERT_ALFRED_DIR", os.path.join(ROOT, "data", "alfred"))
TASK = ("valid_seen/look_at_obj_in_light-AlarmClock-None-DeskLamp-323/"
        "trial_T20190909_044715_250790")


class SimulatorPythonTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(dir="/tmp")
        generate_stubs(cls.tmp.name, "embert/v1/sim.proto")
        cls.sock = os.path.join(cls.tmp.name, "sim.sock")
        ready = os.path.join(cls.tmp.name, "ready")
        cls.log = open(os.path.join(cls.tmp.name, "sim.log"), "w+")
        cls.server = subprocess.Popen(
            [os.path.join(BUILD, "bin", "embert-sim"), "serve", "--listen", "unix:" + cls.sock,
             "--alfred", ALFRED, "--platform", "surfaceless", "--ready-file", ready],
            stdout=cls.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        while not os.path.exists(ready):
            if cls.server.poll() is not None or time.time() > deadline:
                cls.log.seek(0)
                raise RuntimeError("embert-sim did not start: " + cls.log.read())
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

    def test_expert_episode_through_masks(self):
        from embert.v1 import sim_pb2, sim_pb2_grpc
        sim = sim_pb2_grpc.SimulatorStub(self.channel)
        listed = sim.ListTasks(sim_pb2.ListTasksRequest(split="valid_seen", limit=3))
        self.assertEqual(len(listed.tasks), 3)
        self.assertGreater(listed.total, 200)
        ep = sim.CreateEpisode(sim_pb2.CreateEpisodeRequest(task=sim_pb2.TaskRef(alfred=TASK)))
        self.assertEqual(len(ep.observation.panorama.views), 4)
        done = False
        for _ in range(200):
            nxt = sim.GetExpertAction(sim_pb2.GetExpertActionRequest(episode_id=ep.episode_id))
            out = sim.Act(sim_pb2.ActRequest(episode_id=ep.episode_id, action=nxt.action,
                                             mask=nxt.mask))
            if out.done:
                done = True
                break
        self.assertTrue(done)
        self.assertTrue(out.metrics.success)
        self.assertEqual(out.metrics.path_length, ep.expert_steps)
        with self.assertRaises(grpc.RpcError) as err:
            sim.Act(sim_pb2.ActRequest(episode_id=ep.episode_id, action=1))
        self.assertEqual(err.exception.code(), grpc.StatusCode.FAILED_PRECONDITION)
        sim.CloseEpisode(sim_pb2.CloseEpisodeRequest(episode_id=ep.episode_id))
        with self.assertRaises(grpc.RpcError) as err:
            sim.CloseEpisode(sim_pb2.CloseEpisodeRequest(episode_id=ep.episode_id))
        self.assertEqual(err.exception.code(), grpc.StatusCode.NOT_FOUND)

    def test_health_serving(self):
        import health_pb2
        import health_pb2_grpc
        reply = health_pb2_grpc.HealthStub(self.channel).Check(
            health_pb2.HealthCheckRequest(service=""))
        self.assertEqual(reply.status, health_pb2.HealthCheckResponse.SERVING)

    def test_reflection_lists_the_simulator_service(self):
        # ServerReflectionRequest{list_services: "*"} encoded by hand (field 7)
        call = self.channel.stream_stream(
            "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
            request_serializer=None, response_deserializer=None)
        replies = list(call(iter([b"\x3a\x01*"])))
        self.assertEqual(len(replies), 1)
        self.assertIn(b"embert.v1.Simulator", replies[0])

    def test_zz_sigterm_exits_zero(self):
        self.channel.close()
        self.server.send_signal(signal.SIGTERM)
        self.assertEqual(self.server.wait(timeout=30), 0)


if __name__ == "__main__":
    unittest.main()
