"""embertd's Prometheus metrics: a known workload over TCP (N sessions x M steps, a
refused step of each kind, one session closed), then GET /metrics parsed with the
official client's parser, every count checked against the workload, the responses
and GetStats; and the metrics addresses embertd refuses."""
import concurrent.futures
import os
import random
import re
import socket
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.error
import urllib.request

import grpc
from prometheus_client.parser import text_string_to_metric_families

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))
sys.path.insert(0, os.path.join(ROOT, "tests"))
from grpc_stubs import generate_stubs  # noqa: E402

N_SESSIONS = 3
M_STEPS = 4


def make_model(tmp):
    model_dir = os.path.join(tmp, "model")
    subprocess.run([os.path.join(ROOT, "scripts", "make-random-model"), model_dir,
                    "--size", "tiny", "--seed", "1"], check=True, capture_output=True)
    return model_dir


def start_embertd(tmp, name, args):
    """Starts embertd with `args` and a ready file; returns (process, log path, gRPC addresses).
    The addresses are empty when embertd exited before serving."""
    ready = os.path.join(tmp, name + ".ready")
    log_path = os.path.join(tmp, name + ".log")
    with open(log_path, "w") as log:
        proc = subprocess.Popen([os.path.join(BUILD, "bin", "embertd"), "--threads", "1",
                                 "--ready-file", ready] + args, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.time() + 20
    while not os.path.exists(ready):
        if proc.poll() is not None:
            return proc, log_path, []
        if time.time() > deadline:
            proc.kill()
            raise RuntimeError("embertd did not start: " + open(log_path).read())
        time.sleep(0.02)
    with open(ready) as f:
        return proc, log_path, [line.strip() for line in f if line.strip()]


def metrics_address(log_path):
    """The bound metrics address from the start-up line event=metrics_listening address=HOST:PORT."""
    m = re.search(r"event=metrics_listening address=(\S+)", open(log_path).read())
    return m.group(1) if m else None


def scrape(address, path="/metrics"):
    with urllib.request.urlopen(f"http://{address}{path}", timeout=10) as r:
        return r.headers.get("Content-Type"), r.read().decode("utf-8")


def samples_of(text):
    """{sample name: {frozenset(labels): value}} and {family name: type}, by the official parser."""
    samples, types = {}, {}
    for family in text_string_to_metric_families(text):
        types[family.name] = family.type
        for s in family.samples:
            samples.setdefault(s.name, {})[frozenset(s.labels.items())] = s.value
    return samples, types


def value(samples, name, **labels):
    return samples.get(name, {}).get(frozenset(labels.items()), 0.0)


class EmbertdMetricsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        generate_stubs(cls.tmp.name, "embert/v1/agent.proto")
        cls.model_dir = make_model(cls.tmp.name)
        cls.server, cls.log_path, addresses = start_embertd(
            cls.tmp.name, "embertd", ["--model-dir", cls.model_dir, "--listen", "127.0.0.1:0",
                                      "--metrics-listen", "127.0.0.1:0", "--max-queue-delay-us", "20000"])
        if not addresses:
            raise RuntimeError("embertd exited: " + open(cls.log_path).read())
        cls.grpc_address = addresses[0]
        cls.metrics_address = metrics_address(cls.log_path)
        cls.channel = grpc.insecure_channel(cls.grpc_address)

    @classmethod
    def tearDownClass(cls):
        cls.channel.close()
        if cls.server.poll() is None:
            cls.server.kill()
            cls.server.wait()
        cls.tmp.cleanup()

    def test_counts_match_a_known_workload(self):
        from embert.v1 import agent_pb2, agent_pb2_grpc, common_pb2
        self.assertIsNotNone(self.metrics_address, open(self.log_path).read())
        self.assertRegex(self.metrics_address, r"^127\.0\.0\.1:[1-9][0-9]*$")
        agent = agent_pb2_grpc.AgentStub(self.channel)
        info = agent.GetModelInfo(agent_pb2.GetModelInfoRequest())

        def panorama(rng):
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

        def run_session(k):
            # "guided" turns every rule on; every other step reports its action failed so that
            # rules revise some steps
            rng = random.Random(k)
            created = agent.CreateSession(agent_pb2.CreateSessionRequest(
                goal="Put a washed apple in the fridge.", instructions=["Walk to the sink."],
                options=agent_pb2.SessionOptions(policy="guided")))
            responses, last = [], None
            for t in range(M_STEPS):
                request = agent_pb2.StepRequest(session_id=created.session_id, panorama=panorama(rng))
                if last is not None:
                    request.last_action_result.action = last.action
                    request.last_action_result.success = t % 2 == 0
                    if t % 2 == 1:
                        request.last_action_result.failure_reason = common_pb2.FAILURE_REASON_BLOCKED
                last = agent.Step(request)
                responses.append(last)
            return created.session_id, responses

        with concurrent.futures.ThreadPoolExecutor(N_SESSIONS) as pool:
            results = list(pool.map(run_session, range(N_SESSIONS)))
        responses = [r for _, rs in results for r in rs]
        self.assertEqual(len(responses), N_SESSIONS * M_STEPS)

        # refusals: one INVALID_ARGUMENT, one NOT_FOUND Step; one session closed, then NOT_FOUND
        bad = agent_pb2.StepRequest(session_id="not-a-session", panorama=panorama(random.Random(9)))
        with self.assertRaises(grpc.RpcError) as err:
            agent.Step(bad)
        self.assertEqual(err.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        bad.session_id = "0" * 32
        with self.assertRaises(grpc.RpcError) as err:
            agent.Step(bad)
        self.assertEqual(err.exception.code(), grpc.StatusCode.NOT_FOUND)
        closed_id = results[0][0]
        agent.CloseSession(agent_pb2.CloseSessionRequest(session_id=closed_id))
        with self.assertRaises(grpc.RpcError) as err:
            agent.GetSession(agent_pb2.GetSessionRequest(session_id=closed_id))
        self.assertEqual(err.exception.code(), grpc.StatusCode.NOT_FOUND)
        stats = agent.GetStats(agent_pb2.GetStatsRequest())

        content_type, text = scrape(self.metrics_address)
        self.assertEqual(content_type, "text/plain; version=0.0.4")
        samples, types = samples_of(text)
        steps = N_SESSIONS * M_STEPS

        # types (the parser drops a counter's _total from its family name)
        self.assertEqual(types["embertd_steps"], "counter")
        self.assertEqual(types["embertd_rpcs"], "counter")
        self.assertEqual(types["embertd_sessions"], "gauge")
        for h in ("embertd_step_latency_seconds", "embertd_step_queue_wait_seconds",
                  "embertd_batch_model_seconds", "embertd_batch_size"):
            self.assertEqual(types[h], "histogram", h)

        # calls by method and code
        rpcs = "embertd_rpcs_total"
        self.assertEqual(value(samples, rpcs, method="Step", code="OK"), steps)
        self.assertEqual(value(samples, rpcs, method="Step", code="INVALID_ARGUMENT"), 1)
        self.assertEqual(value(samples, rpcs, method="Step", code="NOT_FOUND"), 1)
        self.assertEqual(value(samples, rpcs, method="CreateSession", code="OK"), N_SESSIONS)
        self.assertEqual(value(samples, rpcs, method="CloseSession", code="OK"), 1)
        self.assertEqual(value(samples, rpcs, method="GetSession", code="NOT_FOUND"), 1)
        self.assertEqual(value(samples, rpcs, method="GetModelInfo", code="OK"), 1)
        self.assertEqual(value(samples, rpcs, method="GetStats", code="OK"), 1)
        self.assertEqual(sum(samples[rpcs].values()), steps + 2 + N_SESSIONS + 1 + 1 + 1 + 1)

        # steps and their histograms
        self.assertEqual(value(samples, "embertd_steps_total"), steps)
        self.assertEqual(value(samples, "embertd_steps_total"), stats.steps)
        self.assertEqual(value(samples, "embertd_steps_replayed_total"), 0)
        for h in ("embertd_step_latency_seconds", "embertd_step_queue_wait_seconds"):
            self.assertEqual(value(samples, h + "_count"), steps, h)
            self.check_histogram(samples, h)
        self.assertAlmostEqual(value(samples, "embertd_step_latency_seconds_sum"),
                               sum(r.timing.server_ms for r in responses) / 1000, places=6)
        self.assertAlmostEqual(value(samples, "embertd_step_queue_wait_seconds_sum"),
                               sum(r.timing.queue_ms for r in responses) / 1000, places=6)

        # batches: one observation per model call, the sizes add up to the network steps
        network_steps = sum(1 for r in responses if r.timing.batch_size > 0)
        self.assertGreater(network_steps, 0)
        self.assertEqual(value(samples, "embertd_batch_size_sum"), network_steps)
        self.assertEqual(value(samples, "embertd_batch_size_count"), stats.batches)
        self.assertEqual(value(samples, "embertd_batch_model_seconds_count"), stats.batches)
        self.assertEqual(value(samples, "embertd_batch_size_sum"),
                         sum((k + 1) * n for k, n in enumerate(stats.batch_size_counts)))
        self.check_histogram(samples, "embertd_batch_size")
        self.check_histogram(samples, "embertd_batch_model_seconds")

        # revisions by rule: each step counts once per rule it names
        expected = {}
        for r in responses:
            for rule in {v.rule for v in r.revisions}:
                expected[rule] = expected.get(rule, 0) + 1
        self.assertTrue(expected, "reported failures make rules revise steps")
        got = {dict(labels)["rule"]: v for labels, v in samples.get("embertd_step_revisions_total", {}).items()}
        self.assertEqual(got, expected)
        self.assertEqual(got, dict(stats.revisions))

        # sessions
        self.assertEqual(value(samples, "embertd_sessions"), N_SESSIONS - 1)
        self.assertEqual(value(samples, "embertd_sessions_created_total"), N_SESSIONS)
        self.assertEqual(value(samples, "embertd_sessions_closed_total"), 1)
        self.assertGreater(value(samples, "embertd_session_bytes"), 0)
        self.assertEqual(value(samples, "embertd_session_bytes"), stats.session_bytes)
        self.assertEqual(value(samples, "embertd_queued_steps"), 0)

    def check_histogram(self, samples, name):
        buckets = sorted(((float(dict(labels)["le"]), v) for labels, v in samples[name + "_bucket"].items()))
        counts = [v for _, v in buckets]
        self.assertEqual(counts, sorted(counts), name + ": buckets are cumulative")
        self.assertEqual(buckets[-1][0], float("inf"), name)
        self.assertEqual(buckets[-1][1], value(samples, name + "_count"), name)

    def test_other_paths_are_not_found(self):
        with self.assertRaises(urllib.error.HTTPError) as err:
            scrape(self.metrics_address, "/")
        self.assertEqual(err.exception.code, 404)


class EmbertdMetricsAddressTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.model_dir = make_model(cls.tmp.name)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def start(self, name, extra):
        proc, log_path, addresses = start_embertd(
            self.tmp.name, name, ["--model-dir", self.model_dir, "--listen", "127.0.0.1:0"] + extra)
        self.addCleanup(lambda: (proc.poll() is None and proc.kill(), proc.wait()))
        return proc, log_path, addresses

    def test_off_by_default(self):
        proc, log_path, addresses = self.start("default", [])
        self.assertTrue(addresses)
        self.assertIsNone(metrics_address(log_path))

    def test_a_port_in_use_refuses_to_start(self):
        holder = socket.socket()
        self.addCleanup(holder.close)
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        taken = f"127.0.0.1:{holder.getsockname()[1]}"
        proc, log_path, addresses = self.start("taken", ["--metrics-listen", taken])
        self.assertEqual(addresses, [])
        self.assertEqual(proc.wait(timeout=20), 1)
        log = open(log_path).read()
        self.assertIn(f"cannot listen for metrics on '{taken}'", log)
        self.assertIn("Address already in use", log)

    def test_an_address_that_is_not_host_port_is_refused(self):
        proc, log_path, addresses = self.start("nonsense", ["--metrics-listen", "9464"])
        self.assertEqual(addresses, [])
        self.assertEqual(proc.wait(timeout=20), 2)
        self.assertIn('metrics_listen = "9464" is not HOST:PORT', open(log_path).read())


if __name__ == "__main__":
    unittest.main()
