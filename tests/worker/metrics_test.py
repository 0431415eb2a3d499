"""embert-sim's Prometheus metrics: a known workload over TCP (two episodes, actions
that succeed and fail, a refused Act, observations, one episode closed), then
GET /metrics parsed with the official client's parser and every count checked
against the workload and the responses; and the metrics addresses it refuses."""
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request

import grpc
from prometheus_client.parser import text_string_to_metric_families

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))
sys.path.insert(0, os.path.join(ROOT, "tests"))
from grpc_stubs import generate_stubs  # noqa: E402
ALFRED = os.environ.get("EMBERT_ALFRED_DIR", os.path.join(ROOT, "data", "alfred"))
TASK = ("valid_seen/look_at_obj_in_light-AlarmClock-None-DeskLamp-323/"
        "trial_T20190909_044715_250790")


def start_sim(tmp, name, extra):
    """Starts `embert-sim serve` with `extra`; returns (process, log path, gRPC addresses), the
    addresses empty when it exited before serving."""
    ready = os.path.join(tmp, name + ".ready")
    log_path = os.path.join(tmp, name + ".log")
    with open(log_path, "w") as log:
        proc = subprocess.Popen(
            [os.path.join(BUILD, "bin", "embert-sim"), "serve", "--listen", "127.0.0.1:0", "--alfred", ALFRED,
             "--platform", "surfaceless", "--ready-file", ready] + extra,
            stdout=log, stderr=subprocess.STDOUT)
    deadline = time.time() + 30
    while not os.path.exists(ready):
        if proc.poll() is not None:
            return proc, log_path, []
        if time.time() > deadline:
            proc.kill()
            raise RuntimeError("embert-sim did not start: " + open(log_path).read())
        time.sleep(0.02)
    with open(ready) as f:
        return proc, log_path, [line.strip() for line in f if line.strip()]


def metrics_address(log_path):
    m = re.search(r"event=metrics_listening address=(\S+)", open(log_path).read())
    return m.group(1) if m else None


def samples_of(text):
    samples, types = {}, {}
    for family in text_string_to_metric_families(text):
        types[family.name] = family.type
        for s in family.samples:
            samples.setdefault(s.name, {})[frozenset(s.labels.items())] = s.value
    return samples, types


def value(samples, name, **labels):
    return samples.get(name, {}).get(frozenset(labels.items()), 0.0)


class SimMetricsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(dir="/tmp")
        generate_stubs(cls.tmp.name, "embert/v1/sim.proto")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def start(self, name, extra):
        proc, log_path, addresses = start_sim(self.tmp.name, name, extra)
        self.addCleanup(lambda: (proc.poll() is None and proc.kill(), proc.wait()))
        return proc, log_path, addresses

    def test_counts_match_a_known_workload(self):
        from embert.v1 import common_pb2, sim_pb2, sim_pb2_grpc
        proc, log_path, addresses = self.start("sim", ["--metrics-listen", "127.0.0.1:0"])
        self.assertTrue(addresses, open(log_path).read())
        address = metrics_address(log_path)
        self.assertRegex(address or "", r"^127\.0\.0\.1:[1-9][0-9]*$", open(log_path).read())
        channel = grpc.insecure_channel(addresses[0])
        self.addCleanup(channel.close)
        sim = sim_pb2_grpc.SimulatorStub(channel)

        acts = []  # every ActResponse
        renders = 0  # observations rendered: CreateEpisode, Act answered OK, GetObservation
        first = sim.CreateEpisode(sim_pb2.CreateEpisodeRequest(task=sim_pb2.TaskRef(alfred=TASK)))
        second = sim.CreateEpisode(sim_pb2.CreateEpisodeRequest(task=sim_pb2.TaskRef(alfred=TASK)))
        renders += 2
        # seven LookUps: the horizon stops at -30, so at least one fails (horizon_limit)
        for _ in range(7):
            acts.append(sim.Act(sim_pb2.ActRequest(episode_id=first.episode_id,
                                                   action=common_pb2.ACTION_LOOK_UP)))
        experts = 3
        for _ in range(experts):
            nxt = sim.GetExpertAction(sim_pb2.GetExpertActionRequest(episode_id=second.episode_id))
            acts.append(sim.Act(sim_pb2.ActRequest(episode_id=second.episode_id, action=nxt.action,
                                                   mask=nxt.mask)))
        renders += len(acts)
        with self.assertRaises(grpc.RpcError) as err:
            sim.Act(sim_pb2.ActRequest(episode_id=second.episode_id, action=common_pb2.ACTION_UNSPECIFIED))
        self.assertEqual(err.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        sim.GetObservation(sim_pb2.GetObservationRequest(episode_id=second.episode_id))
        renders += 1
        sim.CloseEpisode(sim_pb2.CloseEpisodeRequest(episode_id=first.episode_id))
        with self.assertRaises(grpc.RpcError) as err:
            sim.CloseEpisode(sim_pb2.CloseEpisodeRequest(episode_id=first.episode_id))
        self.assertEqual(err.exception.code(), grpc.StatusCode.NOT_FOUND)

        with urllib.request.urlopen(f"http://{address}/metrics", timeout=10) as r:
            self.assertEqual(r.headers.get("Content-Type"), "text/plain; version=0.0.4")
            samples, types = samples_of(r.read().decode("utf-8"))

        self.assertEqual(types["embert_sim_actions"], "counter")
        self.assertEqual(types["embert_sim_episodes"], "gauge")
        for h in ("embert_sim_render_seconds", "embert_sim_perception_seconds",
                  "embert_sim_render_queue_wait_seconds"):
            self.assertEqual(types[h], "histogram", h)

        rpcs = "embert_sim_rpcs_total"
        self.assertEqual(value(samples, rpcs, method="CreateEpisode", code="OK"), 2)
        self.assertEqual(value(samples, rpcs, method="Act", code="OK"), len(acts))
        self.assertEqual(value(samples, rpcs, method="Act", code="INVALID_ARGUMENT"), 1)
        self.assertEqual(value(samples, rpcs, method="GetExpertAction", code="OK"), experts)
        self.assertEqual(value(samples, rpcs, method="GetObservation", code="OK"), 1)
        self.assertEqual(value(samples, rpcs, method="CloseEpisode", code="OK"), 1)
        self.assertEqual(value(samples, rpcs, method="CloseEpisode", code="NOT_FOUND"), 1)
        self.assertEqual(sum(samples[rpcs].values()), 2 + len(acts) + 1 + experts + 1 + 2)

        # actions by outcome, as the responses report them
        expected = {}
        for a in acts:
            outcome = ("success" if a.result.success else
                       common_pb2.FailureReason.Name(a.result.failure_reason)[len("FAILURE_REASON_"):].lower())
            expected[outcome] = expected.get(outcome, 0) + 1
        self.assertIn("horizon_limit", expected)
        self.assertIn("success", expected)
        got = {dict(labels)["outcome"]: v for labels, v in samples["embert_sim_actions_total"].items()}
        self.assertEqual(got, expected)

        # episodes
        self.assertEqual(value(samples, "embert_sim_episodes"), 1)
        self.assertEqual(value(samples, "embert_sim_episodes_created_total"), 2)
        self.assertEqual(value(samples, "embert_sim_episodes_closed_total"), 1)
        self.assertEqual(value(samples, "embert_sim_episodes_expired_total"), 0)

        # one render and one perception time per observation
        for h in ("embert_sim_render_seconds", "embert_sim_perception_seconds"):
            self.assertEqual(value(samples, h + "_count"), renders, h)
            self.assertGreater(value(samples, h + "_sum"), 0, h)
            buckets = sorted((float(dict(l)["le"]), v) for l, v in samples[h + "_bucket"].items())
            self.assertEqual([v for _, v in buckets], sorted(v for _, v in buckets), h)
            self.assertEqual(buckets[-1], (float("inf"), renders), h)
        # every call that waited for a render thread: CreateEpisode, Act (the refused one too), GetObservation
        self.assertEqual(value(samples, "embert_sim_render_queue_wait_seconds_count"), 2 + len(acts) + 1 + 1)

    def test_a_port_in_use_refuses_to_start(self):
        holder = socket.socket()
        self.addCleanup(holder.close)
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        taken = f"127.0.0.1:{holder.getsockname()[1]}"
        proc, log_path, addresses = self.start("taken", ["--metrics-listen", taken])
        self.assertEqual(addresses, [])
        self.assertEqual(proc.wait(timeout=30), 1)
        self.assertIn(f"cannot listen for metrics on '{taken}'", open(log_path).read())

    def test_an_address_that_is_not_host_port_is_refused(self):
        proc, log_path, addresses = self.start("nonsense", ["--metrics-listen", "localhost"])
        self.assertEqual(addresses, [])
        self.assertEqual(proc.wait(timeout=30), 2)
        self.assertIn('metrics_listen = "localhost" is not HOST:PORT', open(log_path).read())

    def test_off_by_default(self):
        proc, log_path, addresses = self.start("default", [])
        self.assertTrue(addresses)
        self.assertIsNone(metrics_address(log_path))


if __name__ == "__main__":
    unittest.main()
