"""Both daemons' logs, in both formats (log_format): every line of a real start-up, a few
calls (one echoing a request field with quotes, a newline and '=' at debug level, one refused
with a warning whose reason quotes a value) and a SIGTERM shutdown, parsed strictly: JSON lines
with Python's json module, logfmt with the strict parser below. About 10 s."""
import json
import os
import re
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

KEY = r"[A-Za-z_][A-Za-z0-9_.]*"
BARE = r'[\x21\x23-\x3c\x3e-\x5b\x5d-\x7e]+'  # printable ASCII but space, '"', '=', '\'
QUOTED = r'"(?:[\x20\x21\x23-\x5b\x5d-\x7e]|\\["\\nrt]|\\x[0-9a-f]{2})*"'
FIELD = re.compile(rf"({KEY})=({BARE}|{QUOTED})")
ESCAPES = {'"': '"', "\\": "\\", "n": "\n", "r": "\r", "t": "\t"}
TS = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{6}Z$")
LEVELS = {"trace", "debug", "info", "warning", "error", "critical"}
NASTY = 'x" y=z\nq\\w'  # a session id no server accepts, echoed at debug level


def parse_logfmt(line):
    """The fields of one logfmt line as [(key, decoded value)]; raises ValueError on anything
    that is not space-separated key=value with bare or quoted, escaped values."""
    fields, pos = [], 0
    while pos < len(line):
        m = FIELD.match(line, pos)
        if m is None:
            raise ValueError(f"not key=value at column {pos}: {line!r}")
        value = m.group(2)
        if value.startswith('"'):
            value = re.sub(r'\\x([0-9a-f]{2})|\\(.)',
                           lambda e: chr(int(e.group(1), 16)) if e.group(1) else ESCAPES[e.group(2)],
                           value[1:-1])
        fields.append((m.group(1), value))
        pos = m.end()
        if pos < len(line):
            if line[pos] != " ":
                raise ValueError(f"no space after a field at column {pos}: {line!r}")
            pos += 1
    return fields


def parse_json(line):
    obj = json.loads(line)
    if not isinstance(obj, dict) or not all(isinstance(v, str) for v in obj.values()):
        raise ValueError(f"not an object of strings: {line!r}")
    return list(obj.items())


def start(tmp, name, argv):
    ready = os.path.join(tmp, name + ".ready")
    err_path = os.path.join(tmp, name + ".stderr")
    with open(err_path, "w") as err:
        proc = subprocess.Popen(argv + ["--ready-file", ready], stdout=subprocess.DEVNULL, stderr=err)
    deadline = time.time() + 30
    while not os.path.exists(ready):
        if proc.poll() is not None or time.time() > deadline:
            proc.kill()
            raise RuntimeError(f"{name} did not start: " + open(err_path).read())
        time.sleep(0.02)
    with open(ready) as f:
        return proc, err_path, [a.strip() for a in f if a.strip()]


def stop(proc):
    proc.send_signal(signal.SIGTERM)
    return proc.wait(timeout=30)


class DaemonLogsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(dir="/tmp")
        generate_stubs(cls.tmp.name, "embert/v1/agent.proto")
        generate_stubs(cls.tmp.name, "embert/v1/sim.proto")
        cls.model_dir = os.path.join(cls.tmp.name, "model")
        subprocess.run([os.path.join(ROOT, "scripts", "make-random-model"), cls.model_dir,
                        "--size", "tiny", "--seed", "1"], check=True, capture_output=True)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def lines_of(self, path, parse):
        """Every stderr line parsed, as [{key: value}] in order; the keys start ts, level."""
        records = []
        with open(path, "rb") as f:
            text = f.read().decode("ascii" if parse is parse_logfmt else "utf-8")
        self.assertTrue(text.endswith("\n"), text)
        for line in text[:-1].split("\n"):
            fields = parse(line)
            keys = [k for k, _ in fields]
            self.assertEqual(keys[:3], ["ts", "level", "event"], line)
            self.assertEqual(len(keys), len(set(keys)), line)
            record = dict(fields)
            self.assertRegex(record["ts"], TS)
            self.assertIn(record["level"], LEVELS)
            records.append(record)
        return records

    def embertd_workload(self, fmt):
        from embert.v1 import agent_pb2, agent_pb2_grpc
        import health_pb2
        import health_pb2_grpc
        proc, err_path, addresses = start(self.tmp.name, "embertd-" + fmt, [
            os.path.join(BUILD, "bin", "embertd"), "--model-dir", self.model_dir, "--threads", "1",
            "--listen", "127.0.0.1:0", "--log-level", "debug", "--log-format", fmt])
        with grpc.insecure_channel(addresses[0]) as channel:
            health = health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest())
            self.assertEqual(health.status, health_pb2.HealthCheckResponse.SERVING)
            agent = agent_pb2_grpc.AgentStub(channel)
            agent.GetModelInfo(agent_pb2.GetModelInfoRequest())
            request = agent_pb2.CreateSessionRequest(goal="Put a mug away.", instructions=["Go."],
                                                     session_id="ab" * 16)
            created = agent.CreateSession(request)
            request.goal = "Something else."  # the same id, another request: refused with a warning
            with self.assertRaises(grpc.RpcError) as e:
                agent.CreateSession(request)
            self.assertEqual(e.exception.code(), grpc.StatusCode.ALREADY_EXISTS)
            with self.assertRaises(grpc.RpcError) as e:
                agent.Step(agent_pb2.StepRequest(session_id=NASTY))
            self.assertEqual(e.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
            agent.CloseSession(agent_pb2.CloseSessionRequest(session_id=created.session_id))
        self.assertEqual(stop(proc), 0)
        return err_path

    def check_embertd(self, fmt, parse):
        records = self.lines_of(self.embertd_workload(fmt), parse)
        events = [r["event"] for r in records]
        for e in ("model_loaded", "listening", "serving", "session_created", "session_refused",
                  "step_received", "session_closed", "shutdown_started", "shutdown_done"):
            self.assertIn(e, events)
        self.assertEqual(events[-1], "shutdown_done")
        echoed = [r for r in records if r["event"] == "step_received"]
        self.assertEqual([r["session"] for r in echoed], [NASTY])
        refused = next(r for r in records if r["event"] == "session_refused")
        self.assertEqual(refused["level"], "warning")
        self.assertIn('session_id = "' + "ab" * 16 + '" is already open', refused["reason"])
        self.assertEqual(refused["tenant"], "")
        loaded = next(r for r in records if r["event"] == "model_loaded")
        self.assertEqual(loaded["dir"], self.model_dir)

    def test_embertd_logfmt(self):
        self.check_embertd("logfmt", parse_logfmt)

    def test_embertd_json(self):
        self.check_embertd("json", parse_json)

    def check_sim(self, fmt, parse):
        from embert.v1 import common_pb2, sim_pb2, sim_pb2_grpc
        proc, err_path, addresses = start(self.tmp.name, "sim-" + fmt, [
            os.path.join(BUILD, "bin", "embert-sim"), "serve", "--listen", "127.0.0.1:0",
            "--platform", "surfaceless", "--log-level", "debug", "--log-format", fmt])
        with grpc.insecure_channel(addresses[0]) as channel:
            sim = sim_pb2_grpc.SimulatorStub(channel)
            task = sim_pb2.TaskRef(generated=sim_pb2.GeneratedTaskSpec(split="valid_seen", seed=3))
            episode = sim.CreateEpisode(sim_pb2.CreateEpisodeRequest(task=task))
            sim.Act(sim_pb2.ActRequest(episode_id=episode.episode_id, action=common_pb2.ACTION_LOOK_UP))
            sim.CloseEpisode(sim_pb2.CloseEpisodeRequest(episode_id=episode.episode_id))
        self.assertEqual(stop(proc), 0)
        records = self.lines_of(err_path, parse)
        events = [r["event"] for r in records]
        for e in ("listening", "serving", "episode_created", "episode_closed", "shutdown_done"):
            self.assertIn(e, events)
        serving = next(r for r in records if r["event"] == "serving")
        self.assertIn(" ", serving["renderer"])  # a value with spaces stays one field

    def test_sim_logfmt(self):
        self.check_sim("logfmt", parse_logfmt)

    def test_sim_json(self):
        self.check_sim("json", parse_json)

    def test_the_strict_parser_refuses_what_is_not_logfmt(self):
        self.assertEqual(parse_logfmt('a=1 b="x \\"y\\" \\x00"'), [("a", "1"), ("b", 'x "y" \x00')])
        for bad in ('a=x y', 'a="unclosed', 'a=x=y', 'a="bad \\q"', '2026-01-01T00:00:00Z level=info',
                    'a=1  b=2', 'a="\n"'):
            with self.assertRaises(ValueError, msg=bad):
                parse_logfmt(bad)

    def test_a_log_format_the_daemons_do_not_know_is_refused(self):
        for argv, key in (([os.path.join(BUILD, "bin", "embertd"), "--model-dir", self.model_dir],
                           "log_format"),
                          ([os.path.join(BUILD, "bin", "embert-sim"), "serve"], "log_format")):
            run = subprocess.run(argv + ["--log-format", "text"], capture_output=True, text=True, timeout=60)
            self.assertEqual(run.returncode, 2, run.stderr)
            self.assertIn(f'{key} = "text" is not one of logfmt|json', run.stderr)


if __name__ == "__main__":
    unittest.main()
