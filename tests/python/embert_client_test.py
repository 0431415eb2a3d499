"""embert_client as a user gets it: `pip install ./python` into a fresh venv (the script re-runs
itself in it), then sessions, an episode between the real embertd and embert-sim (the same
trajectory `embert run` gives), SimEnv, the default addresses; both daemons with mutual TLS and
tokens; and, against a recording server of this file, the token metadata, Step's retries and
TLS."""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))
ALFRED = os.environ.get("EMBERT_ALFRED_DIR", os.path.join(ROOT, "data", "alfred"))
VENV = os.environ.get("EMBERT_CLIENT_TEST_VENV")
# a look-at task (navigation only under the model) and a pick-and-place one the shipped model
# interacts in under the guided policy
LOOK_TASK = ("valid_seen/look_at_obj_in_light-AlarmClock-None-DeskLamp-323/"
             "trial_T20190909_044715_250790")
PICK_TASK = "valid_seen/pick_and_place_simple-Cloth-None-BathtubBasin-405/trial_T20190906_162502_940304"


def install_and_rerun():
    """Makes the venv, installs python/ with pip (offline: --no-index) and runs this file in it."""
    tmp = tempfile.mkdtemp(prefix="embert_client_venv_", dir="/tmp")
    try:
        venv = os.path.join(tmp, "venv")
        subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", venv], check=True)
        pip = subprocess.run([os.path.join(venv, "bin", "pip"), "install", "--no-index",
                              os.path.join(ROOT, "python")], capture_output=True, text=True)
        if pip.returncode != 0:
            print(pip.stdout, pip.stderr, file=sys.stderr)
            return 1
        env = dict(os.environ, EMBERT_CLIENT_TEST_VENV=venv)
        return subprocess.run([os.path.join(venv, "bin", "python"), os.path.abspath(__file__),
                               *sys.argv[1:]], env=env).returncode
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def start_daemon(argv, ready, log_path):
    log = open(log_path, "w+")
    proc = subprocess.Popen(argv + ["--ready-file", ready], stdout=log, stderr=subprocess.STDOUT)
    deadline = time.time() + 60
    while not os.path.exists(ready):
        if proc.poll() is not None or time.time() > deadline:
            log.seek(0)
            proc.kill()
            raise RuntimeError(f"{argv[0]} did not start: {log.read()}")
        time.sleep(0.02)
    return proc, log


def make_certs(d):
    """A CA (ca.pem), and server.pem/key (localhost, 127.0.0.1) and client.pem/key it signed."""
    def openssl(*args):
        subprocess.run(["openssl", *args], check=True, capture_output=True)

    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj",
            "/CN=test-ca", "-keyout", f"{d}/ca.key", "-out", f"{d}/ca.pem")
    for name, cn in (("server", "localhost"), ("client", "client")):
        openssl("req", "-newkey", "rsa:2048", "-nodes", "-subj", f"/CN={cn}", "-keyout",
                f"{d}/{name}.key", "-out", f"{d}/{name}.csr")
        with open(f"{d}/{name}.ext", "w") as f:
            f.write("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
        openssl("x509", "-req", "-in", f"{d}/{name}.csr", "-CA", f"{d}/ca.pem", "-CAkey",
                f"{d}/ca.key", "-CAcreateserial", "-days", "1", "-extfile", f"{d}/{name}.ext",
                "-out", f"{d}/{name}.pem")


def bound_address(ready):
    """The first address a daemon's ready file lists (the server certificate names 127.0.0.1)."""
    with open(ready) as f:
        return f.readline().strip()


class DaemonsTest(unittest.TestCase):
    """Against embertd (models/embert-small) and embert-sim, on Unix sockets."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(dir="/tmp")
        d = cls.tmp.name
        cls.agent_address, cls.sim_address = f"unix:{d}/embertd.sock", f"unix:{d}/sim.sock"
        cls.procs = [
            start_daemon([os.path.join(BUILD, "bin", "embertd"), "--model",
                          os.path.join(ROOT, "models", "embert-small"), "--threads", "1",
                          "--listen", cls.agent_address], f"{d}/embertd.ready", f"{d}/embertd.log"),
            start_daemon([os.path.join(BUILD, "bin", "embert-sim"), "serve", "--listen",
                          cls.sim_address, "--alfred", ALFRED, "--platform", "surfaceless",
                          "--render-threads", "1"], f"{d}/sim.ready", f"{d}/sim.log"),
        ]
        import embert_client
        cls.ec = embert_client
        cls.agent = embert_client.AgentClient(cls.agent_address).wait_ready()
        cls.sim = embert_client.SimulatorClient(cls.sim_address).wait_ready()

    @classmethod
    def tearDownClass(cls):
        cls.agent.close()
        cls.sim.close()
        for proc, log in cls.procs:
            proc.kill()
            proc.wait()
            log.close()
        cls.tmp.cleanup()

    def first_panorama(self):
        episode = self.sim.create_episode(LOOK_TASK)
        self.sim.close_episode(episode.episode_id)
        return self.ec.fit_panorama(episode.observation.panorama,
                                    list(self.agent.model_info().objects_per_view))

    def test_installed_package_is_the_venvs(self):
        ec = self.ec
        self.assertTrue(ec.__file__.startswith(VENV), ec.__file__)
        for name in ("AgentClient", "SimulatorClient", "SimEnv"):
            self.assertIn(name, ec.__all__)
        # the generated stubs import inside the package, never a top-level embert or grpc.health
        self.assertEqual(ec.agent_pb2.StepRequest.__module__, "embert_client._proto.embert.v1.agent_pb2")
        self.assertEqual(ec.agent_pb2.DESCRIPTOR.name, "embert/v1/agent.proto")
        self.assertNotIn("embert", sys.modules)
        self.assertNotIn("grpc.health", sys.modules)

    def test_health(self):
        self.assertEqual(self.agent.health(), "SERVING")
        self.assertEqual(self.sim.health(), "SERVING")

    def test_session_steps_retry_and_close(self):
        ec = self.ec
        info = self.agent.model_info()
        self.assertEqual(info.actions[-1], "Stop")
        self.assertEqual(info.visual_feature_dim, 256)
        panorama = self.first_panorama()
        before = self.agent.stats()
        session = self.agent.create_session("Look at the clock under the lamp.",
                                            ["Go to the desk.", "Turn on the lamp."])
        self.assertEqual(session.instructions[-1], "stop.")
        outs = [session.step(panorama) for _ in range(3)]
        self.assertEqual([o.step for o in outs], [0, 1, 2])
        self.assertEqual(session.steps, 3)
        # the last step again with its index (an answer lost): its stored response, not applied
        again = self.agent.step(session.id, panorama, step=2)
        self.assertEqual(again, outs[2])
        self.assertEqual(self.agent.stats().steps_replayed, before.steps_replayed + 1)
        with self.assertRaises(ec.ServiceError) as err:
            self.agent.step(session.id, panorama, step=7)
        self.assertEqual(err.exception.code.name, "FAILED_PRECONDITION")
        self.assertIn("step = 7", str(err.exception))
        self.assertEqual(session.info().steps, 3)
        self.assertEqual(session.close().steps, 3)
        with self.assertRaises(ec.ServiceError) as err:
            self.agent.session_info(session.id)
        self.assertEqual(err.exception.code.name, "NOT_FOUND")
        self.assertTrue(str(err.exception).startswith("embertd: GetSession: NOT_FOUND: "))
        self.assertGreaterEqual(self.agent.stats().steps, before.steps + 3)

    def test_bad_field_is_named(self):
        panorama = self.first_panorama()
        panorama.views[0].detections[0].score = 2.0
        session = self.agent.create_session("Look at the clock.", ["Go to the desk."])
        with self.assertRaises(self.ec.ServiceError) as err:
            session.step(panorama)
        self.assertEqual(err.exception.code.name, "INVALID_ARGUMENT")
        self.assertIn("panorama.views[0].detections[0].score = 2", err.exception.details)
        self.assertEqual(session.steps, 0)
        session.close()
        with self.assertRaises(ValueError) as err:
            self.agent.create_session("Look at the clock.", "Go to the desk.")
        self.assertIn("instructions", str(err.exception))

    def test_episode_is_embert_runs(self):
        ec = self.ec
        json_path = os.path.join(self.tmp.name, "run.json")
        subprocess.run([os.path.join(BUILD, "bin", "embert"), "run", "--task", PICK_TASK,
                        "--server", self.agent_address, "--sim", self.sim_address, "--policy",
                        "guided", "--max-steps", "80", "--json", json_path, "--quiet"],
                       check=True, capture_output=True)
        with open(json_path) as f:
            cpp = json.load(f)
        seen = []
        before = self.agent.stats()
        result = ec.run_episode(self.sim, self.agent, PICK_TASK, policy="guided", max_steps=80,
                                on_step=seen.append)
        self.assertEqual(seen, result.trajectory)
        key = ("action", "success", "target", "revisions", "instruction_index", "view",
               "detection", "failure")
        self.assertEqual([tuple(getattr(s, k) for k in key) for s in result.trajectory],
                         [tuple(s[k] for k in key) for s in cpp["trajectory"]])
        self.assertGreater(sum(1 for s in result.trajectory if s.target), 0)  # it interacted
        self.assertEqual((result.success, result.goal_conditions_met, result.steps,
                          result.failures, result.end_reason),
                         (cpp["success"], cpp["gc_met"], cpp["steps"], cpp["failures"],
                          cpp["end_reason"]))
        # both closed
        after = self.agent.stats()
        self.assertEqual(after.sessions_active, before.sessions_active)
        self.assertEqual(after.sessions_closed, before.sessions_closed + 1)

    def test_expert_episode(self):
        result = self.ec.run_episode(self.sim, None, LOOK_TASK)
        self.assertTrue(result.success)
        self.assertEqual(result.end_reason, "stop")
        self.assertEqual(result.steps, result.expert_steps)
        self.assertEqual(result.trajectory[-1].action, "Stop")

    def test_sim_env_expert_rewards(self):
        ec = self.ec
        with ec.SimEnv(self.sim_address) as env:
            obs = env.reset(LOOK_TASK)
            self.assertEqual(len(obs.panorama.views), 4)
            self.assertEqual(env.goal, "look at the clock under the lamp")
            total, done, steps = 0.0, False, 0
            while not done:
                expert = env.expert_action()
                target = expert.mask if ec.actions.is_interaction(expert.action) else None
                obs, reward, done, info = env.step(expert.action_name, target)
                total += reward
                steps += 1
            self.assertTrue(info["metrics"].success)
            self.assertEqual(info["goal_conditions_met"], info["goal_conditions_total"])
            self.assertAlmostEqual(total, 2.0)  # all goal conditions (1) plus success (1)
            with self.assertRaises(RuntimeError):
                env.step("MoveAhead")
            # reset opens the next episode
            env.reset(LOOK_TASK)
            obs, reward, done, info = env.step("MoveAhead")
            self.assertFalse(done)
            self.assertEqual(obs.step, 1)

    def test_sim_env_bad_action(self):
        ec = self.ec
        with ec.SimEnv(self.sim_address, max_steps=5) as env:
            with self.assertRaises(RuntimeError) as err:
                env.step("MoveAhead")
            self.assertIn("reset()", str(err.exception))
            env.reset(LOOK_TASK)
            with self.assertRaises(ValueError) as err:
                env.step("Jump")
            self.assertIn("action = 'Jump' is not an action: one of MoveAhead,", str(err.exception))
            with self.assertRaises(ValueError) as err:
                env.step(99)
            self.assertIn("action = 99 is not an action", str(err.exception))
            with self.assertRaises(ValueError) as err:
                env.step("MoveAhead", 0)
            self.assertIn("given for MoveAhead, which takes none", str(err.exception))
            front = len(env.observation.panorama.views[0].detections)
            with self.assertRaises(ValueError) as err:
                env.step("PickupObject", front)
            self.assertIn(f"object = {front} is outside the front view's {front} detections",
                          str(err.exception))
            # the simulator's own refusal: a mask past the frame, named by the server
            with self.assertRaises(ec.ServiceError) as err:
                env.step("PickupObject", ec.common_pb2.Mask(rle=[89990, 100]))
            self.assertEqual(err.exception.code.name, "INVALID_ARGUMENT")
            self.assertIn("mask", err.exception.details)
            # an interaction with no target fails in the world, not in the call
            obs, reward, done, info = env.step("PickupObject")
            self.assertFalse(info["success"])
            self.assertEqual(info["failure_reason"], "no_target")
            self.assertEqual(reward, 0.0)
            for _ in range(4):
                obs, reward, done, info = env.step("RotateLeft")
            self.assertTrue(done)
            self.assertEqual(ec.sim_pb2.EndReason.Name(info["end_reason"]), "END_REASON_MAX_STEPS")

    def test_default_addresses_from_environment(self):
        ec = self.ec
        saved = {k: os.environ.pop(k, None) for k in ("EMBERT_SERVER", "EMBERT_SIM")}
        try:
            self.assertEqual(ec.AgentClient().address, "127.0.0.1:50051")
            self.assertEqual(ec.SimulatorClient().address, "127.0.0.1:50061")
            os.environ["EMBERT_SERVER"], os.environ["EMBERT_SIM"] = self.agent_address, self.sim_address
            with ec.AgentClient() as agent, ec.SimulatorClient() as sim:
                self.assertEqual(agent.model_info().visual_feature_dim, 256)
                self.assertGreater(sim.list_tasks("valid_seen", limit=2).total, 200)
        finally:
            for k, v in saved.items():
                os.environ.pop(k, None)
                if v is not None:
                    os.environ[k] = v
        with self.assertRaises(ValueError) as err:
            ec.AgentClient("nowhere")
        self.assertIn("address = 'nowhere' is neither host:port nor unix:/path", str(err.exception))
        with self.assertRaises(ec.ServiceError) as err:
            ec.AgentClient(f"unix:{self.tmp.name}/none.sock").wait_ready(0.5)
        self.assertIn("embertd is unreachable", str(err.exception))

    def test_token_does_not_disturb_todays_daemons(self):
        # the daemons read no token yet; a client that sends one still gets answers
        with self.ec.AgentClient(self.agent_address, token="t0ken") as agent:
            self.assertEqual(agent.health(), "SERVING")
            self.assertEqual(agent.model_info().visual_feature_dim, 256)

    def test_examples_run(self):
        env = dict(os.environ, EMBERT_SERVER=self.agent_address, EMBERT_SIM=self.sim_address)
        python = os.path.join(VENV, "bin", "python")
        for script, args in (("agent_session.py", []), ("simulator_expert.py", [LOOK_TASK]),
                             ("sim_env.py", [LOOK_TASK, "--max-steps", "10"]),
                             ("run_episode.py", [LOOK_TASK, "--max-steps", "10"])):
            run = subprocess.run([python, os.path.join(ROOT, "python", "examples", script), *args],
                                 env=env, capture_output=True, text=True, timeout=120)
            self.assertEqual(run.returncode, 0, f"{script}: {run.stdout}{run.stderr}")
            self.assertTrue(run.stdout.strip(), script)


class SecuredDaemonsTest(unittest.TestCase):
    """Against embertd and embert-sim on TCP with mutual TLS and a tokens file of two tenants."""

    @classmethod
    def setUpClass(cls):
        import hashlib
        cls.tmp = tempfile.TemporaryDirectory(dir="/tmp")
        d = cls.tmp.name
        make_certs(d)
        with open(f"{d}/tokens", "w") as f:
            for tenant in ("alice", "bob"):
                f.write(f"{tenant} {hashlib.sha256(f'{tenant}-token'.encode()).hexdigest()}\n")
        security = ["--tls-cert", f"{d}/server.pem", "--tls-key", f"{d}/server.key",
                    "--tls-client-ca", f"{d}/ca.pem", "--auth-tokens-file", f"{d}/tokens"]
        cls.procs = [
            start_daemon([os.path.join(BUILD, "bin", "embertd"), "--model",
                          os.path.join(ROOT, "models", "embert-small"), "--threads", "1",
                          "--listen", "127.0.0.1:0", *security], f"{d}/embertd.ready",
                         f"{d}/embertd.log"),
            start_daemon([os.path.join(BUILD, "bin", "embert-sim"), "serve", "--listen",
                          "127.0.0.1:0", "--alfred", ALFRED, "--platform", "surfaceless",
                          "--render-threads", "1", *security], f"{d}/sim.ready", f"{d}/sim.log"),
        ]
        cls.agent_address = bound_address(f"{d}/embertd.ready")
        cls.sim_address = bound_address(f"{d}/sim.ready")
        import embert_client
        cls.ec = embert_client

    @classmethod
    def tearDownClass(cls):
        for proc, log in cls.procs:
            proc.kill()
            proc.wait()
            log.close()
        cls.tmp.cleanup()

    def tls(self, **extra):
        d = self.tmp.name
        return dict(tls_ca=f"{d}/ca.pem", tls_cert=f"{d}/client.pem", tls_key=f"{d}/client.key",
                    timeout=30, **extra)

    def test_episode_over_tls_with_a_token(self):
        ec = self.ec
        with ec.AgentClient(self.agent_address, **self.tls(token="alice-token")) as agent, \
                ec.SimulatorClient(self.sim_address, **self.tls(token="alice-token")) as sim:
            result = ec.run_episode(sim, agent, LOOK_TASK, max_steps=5)
            self.assertEqual(result.steps, 5)
            self.assertEqual(result.end_reason, "max_steps")
            self.assertEqual(agent.stats().tenants["alice"].steps, 5)

    def test_token_is_checked(self):
        ec = self.ec
        with ec.AgentClient(self.agent_address, **self.tls()) as agent:
            with self.assertRaises(ec.ServiceError) as err:
                agent.model_info()
            self.assertEqual(err.exception.code.name, "UNAUTHENTICATED")
        with ec.AgentClient(self.agent_address, **self.tls(token="mallory-token")) as agent:
            with self.assertRaises(ec.ServiceError) as err:
                agent.model_info()
            self.assertEqual(err.exception.code.name, "UNAUTHENTICATED")
            self.assertNotIn("mallory-token", str(err.exception))
        # a session is its tenant's: another tenant's token does not find it
        with ec.AgentClient(self.agent_address, **self.tls(token="alice-token")) as alice, \
                ec.AgentClient(self.agent_address, **self.tls(token="bob-token")) as bob:
            session = alice.create_session("Look at the clock.", ["Go to the desk."])
            with self.assertRaises(ec.ServiceError) as err:
                bob.session_info(session.id)
            self.assertEqual(err.exception.code.name, "NOT_FOUND")
            self.assertEqual(session.info().steps, 0)
            session.close()
        os.environ["EMBERT_TOKEN"] = "bob-token"
        try:
            with ec.SimEnv(self.sim_address, **self.tls()) as env:
                env.reset(LOOK_TASK)
                self.assertFalse(env.step("MoveAhead")[2])
        finally:
            del os.environ["EMBERT_TOKEN"]

    def test_tls_is_required(self):
        ec = self.ec
        d = self.tmp.name
        # no client certificate: the handshake fails; plaintext: no answer either
        for options in (dict(tls_ca=f"{d}/ca.pem"), {}):
            with ec.SimulatorClient(self.sim_address, token="alice-token", timeout=5,
                                    **options) as sim:
                with self.assertRaises(ec.ServiceError) as err:
                    sim.list_tasks("valid_seen", limit=1)
                self.assertEqual(err.exception.code.name, "UNAVAILABLE")
                self.assertIn("embert-sim is unreachable", str(err.exception))


class RecordingServerTest(unittest.TestCase):
    """A gRPC server of this file in the Agent service's place, recording what the client sends:
    the bearer token, the step indices of retried calls, and a TLS handshake."""

    def setUp(self):
        import grpc
        from concurrent import futures
        import embert_client as ec
        self.ec, self.grpc = ec, grpc
        self.calls = []  # (method, metadata dict, request)
        self.step_failures = []  # status codes the next Steps answer with, in order
        self.tmp = tempfile.TemporaryDirectory(dir="/tmp")
        self.server = grpc.server(futures.ThreadPoolExecutor(max_workers=2))
        pb = ec.agent_pb2

        def handler(name, request_type, reply):
            def run(request, context):
                self.calls.append((name, dict(context.invocation_metadata()), request))
                if name == "Step" and self.step_failures:
                    context.abort(self.step_failures.pop(0), "recording server says no")
                return reply(request)
            return grpc.unary_unary_rpc_method_handler(
                run, request_deserializer=request_type.FromString,
                response_serializer=lambda m: m.SerializeToString())

        self.server.add_generic_rpc_handlers([grpc.method_handlers_generic_handler(
            "embert.v1.Agent", {
                "GetModelInfo": handler("GetModelInfo", pb.GetModelInfoRequest,
                                        lambda r: pb.ModelInfo(visual_feature_dim=256)),
                "Step": handler("Step", pb.StepRequest, lambda r: pb.StepResponse(step=r.step)),
                "CreateSession": handler("CreateSession", pb.CreateSessionRequest,
                                         lambda r: pb.CreateSessionResponse(session_id=r.session_id)),
                "GetSession": handler("GetSession", pb.GetSessionRequest,
                                      lambda r: pb.SessionInfo(session_id=r.session_id)),
                "CloseSession": handler("CloseSession", pb.CloseSessionRequest,
                                        lambda r: pb.CloseSessionResponse()),
            })])

    def tearDown(self):
        self.server.stop(None)
        self.tmp.cleanup()

    def start_insecure(self):
        address = f"unix:{self.tmp.name}/agent.sock"
        self.server.add_insecure_port(address)
        self.server.start()
        return address

    def test_token_on_every_call(self):
        address = self.start_insecure()
        with self.ec.AgentClient(address, token="s3cret") as agent:
            agent.model_info()
            agent.step("0" * 32, self.ec.common_pb2.Panorama(), step=0)
        os.environ["EMBERT_TOKEN"] = "from-env"
        try:
            with self.ec.AgentClient(address) as agent:
                agent.model_info()
        finally:
            del os.environ["EMBERT_TOKEN"]
        with self.ec.AgentClient(address) as agent:
            agent.model_info()
        self.assertEqual([c[1].get("authorization") for c in self.calls],
                         ["Bearer s3cret", "Bearer s3cret", "Bearer from-env", None])
        with self.assertRaises(ValueError) as err:
            self.ec.AgentClient(address, token="two words")
        self.assertIn("token", str(err.exception))

    def test_session_key_on_every_session_call(self):
        address = self.start_insecure()
        with self.ec.AgentClient(address) as agent:
            agent.model_info()
            with agent.create_session("Do it.", ["Walk."]) as session:
                session.step(self.ec.common_pb2.Panorama())
                session.info()
        names = [c[0] for c in self.calls]
        self.assertEqual(names, ["GetModelInfo", "CreateSession", "Step", "GetSession",
                                 "CloseSession"])
        self.assertNotIn("x-embert-session", self.calls[0][1])  # about no session
        proposed = self.calls[1][2].session_id
        self.assertRegex(proposed, r"^[0-9a-f]{32}$")  # the client names the session
        for name, metadata, request in self.calls[1:]:
            self.assertEqual(metadata.get("x-embert-session"), proposed, name)
            self.assertEqual(request.session_id, proposed, name)
        with self.ec.AgentClient(address) as agent:
            self.assertNotEqual(agent.create_session("Do it.", ["Walk."]).id, proposed)

    def test_step_retries_with_the_same_index(self):
        address = self.start_insecure()
        code = self.grpc.StatusCode
        fast = self.ec.RetryPolicy(attempts=3, initial_backoff_s=0.01, max_backoff_s=0.02)
        with self.ec.AgentClient(address, retry=fast) as agent:
            self.step_failures = [code.UNAVAILABLE, code.DEADLINE_EXCEEDED]
            t0 = time.monotonic()
            out = agent.step("0" * 32, self.ec.common_pb2.Panorama(), step=5)
            self.assertGreaterEqual(time.monotonic() - t0, 0.03)  # 0.01 + 0.02 of backoff
            self.assertEqual(out.step, 5)
            self.assertEqual([c[2].step for c in self.calls], [5, 5, 5])
            # the attempts spent: the last error is raised
            self.calls.clear()
            self.step_failures = [code.UNAVAILABLE] * 3
            with self.assertRaises(self.ec.ServiceError) as err:
                agent.step("0" * 32, self.ec.common_pb2.Panorama(), step=6)
            self.assertEqual(err.exception.code, code.UNAVAILABLE)
            self.assertEqual(len(self.calls), 3)
            # other codes, and a step without an index, are not retried
            self.calls.clear()
            self.step_failures = [code.INVALID_ARGUMENT]
            with self.assertRaises(self.ec.ServiceError):
                agent.step("0" * 32, self.ec.common_pb2.Panorama(), step=7)
            self.step_failures = [code.UNAVAILABLE]
            with self.assertRaises(self.ec.ServiceError):
                agent.step("0" * 32, self.ec.common_pb2.Panorama())
            self.assertEqual(len(self.calls), 2)
        self.assertEqual(self.ec.RetryPolicy().backoff_s(1), 0.1)
        self.assertEqual(self.ec.RetryPolicy().backoff_s(10), 2.0)  # capped
        with self.assertRaises(ValueError) as err:
            self.ec.AgentClient(address, retry=self.ec.RetryPolicy(attempts=0))
        self.assertIn("retry.attempts = 0 is outside [1, 100]", str(err.exception))

    def test_mutual_tls(self):
        d = self.tmp.name
        make_certs(d)

        def read(name):
            with open(f"{d}/{name}", "rb") as f:
                return f.read()

        creds = self.grpc.ssl_server_credentials([(read("server.key"), read("server.pem"))],
                                                 root_certificates=read("ca.pem"),
                                                 require_client_auth=True)
        port = self.server.add_secure_port("localhost:0", creds)
        self.server.start()
        address = f"localhost:{port}"
        with self.ec.AgentClient(address, tls_ca=f"{d}/ca.pem", tls_cert=f"{d}/client.pem",
                                 tls_key=f"{d}/client.key", token="s3cret") as agent:
            self.assertEqual(agent.model_info().visual_feature_dim, 256)
        self.assertEqual(self.calls[-1][1]["authorization"], "Bearer s3cret")
        # without the client certificate the server refuses the handshake
        with self.ec.AgentClient(address, tls_ca=f"{d}/ca.pem", timeout=5) as agent:
            with self.assertRaises(self.ec.ServiceError) as err:
                agent.model_info()
            self.assertEqual(err.exception.code, self.grpc.StatusCode.UNAVAILABLE)
        with self.assertRaises(ValueError) as err:
            self.ec.AgentClient(address, tls_cert=f"{d}/client.pem")
        self.assertIn("give both or neither", str(err.exception))
        with self.assertRaises(ValueError) as err:
            self.ec.AgentClient(address, tls_ca=f"{d}/missing.pem")
        self.assertIn("tls_ca = ", str(err.exception))
        self.assertIn("cannot be read: No such file or directory", str(err.exception))


if __name__ == "__main__":
    if VENV is None:
        sys.exit(install_and_rerun())
    unittest.main()
