"""The three programs' command lines as people meet them: exit codes (usage errors 2, --help and
--version 0, docs/operations.md "Exit codes"), task names accepted in the same forms by `embert
run`, `embert-sim render` and `embert-sim replay`, and `embert run --record` writing H.264 that
browsers play (ffprobe: h264, yuv420p, the moov box before mdat), front view or all four.
About 25 s."""
import json
import os
import shutil
import struct
import subprocess
import tempfile
import time
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))
ALFRED = os.environ.get("EMBERT_ALFRED_DIR", os.path.join(ROOT, "data", "alfred"))
EMBERTD = os.path.join(BUILD, "bin", "embertd")
SIM = os.path.join(BUILD, "bin", "embert-sim")
EMBERT = os.path.join(BUILD, "bin", "embert")


def run(*argv, timeout=120, **kw):
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=timeout, **kw)


def top_level_boxes(path):
    """The MP4's top-level box types in file order."""
    boxes = []
    with open(path, "rb") as f:
        data = f.read()
    pos = 0
    while pos + 8 <= len(data):
        size, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if size == 1:
            size = struct.unpack(">Q", data[pos + 8:pos + 16])[0]
        boxes.append(kind.decode("ascii"))
        if size < 8:
            break
        pos += size
    return boxes


def first_alfred_trial():
    split = os.path.join(ALFRED, "json_2.1.0", "valid_seen")
    if not os.path.isdir(split):
        return None
    task = sorted(os.listdir(split))[0]
    trial = sorted(os.listdir(os.path.join(split, task)))[0]
    return os.path.join(split, task, trial)


class ExitCodesTest(unittest.TestCase):
    def test_usage_errors_exit_2(self):
        cases = [
            [EMBERTD, "--no-such-flag"],
            [EMBERTD, "--max-batch", "lots"],
            [EMBERTD, "--max-batch", "100000"],  # out of range: the config's check
            [EMBERTD, "--log-format", "yaml"],
            [SIM, "--no-such-flag"],
            [SIM, "serve", "--render-threads", "many"],
            [SIM, "serve", "--log-level", "loud"],
            [SIM, "replay", "--limit", "x"],
            [SIM, "render", "--out", "/tmp/x", "--task", "valid_seen/only-two"],
            [SIM, "replay", "--task", "generated/train/x"],
            [EMBERT, "--no-such-flag"],
            [EMBERT, "run", "--task", "generated/valid_seen/1", "--agent", "robot"],
            [EMBERT, "run", "--task", "not-a-task"],
            [EMBERT, "--log-format", "xml", "health"],
        ]
        for argv in cases:
            r = run(*argv)
            self.assertEqual(r.returncode, 2, f"{argv[1:]}: {r.stdout}{r.stderr}")
            self.assertTrue(r.stderr.strip(), f"{argv[1:]} said nothing on stderr")

    def test_help_and_version_exit_0_on_stdout(self):
        for program in (EMBERTD, SIM, EMBERT):
            for flag in ("--help", "--version"):
                r = run(program, flag)
                self.assertEqual(r.returncode, 0, f"{program} {flag}: {r.stderr}")
                self.assertTrue(r.stdout.strip(), f"{program} {flag}")
        self.assertEqual(run(SIM, "replay", "--help").returncode, 0)
        self.assertEqual(run(EMBERT, "run", "--help").returncode, 0)


class TaskNamesTest(unittest.TestCase):
    def test_replay_takes_generated_tasks(self):
        with tempfile.TemporaryDirectory() as tmp:
            r = run(SIM, "replay", "--task", "generated/valid_seen/3", "--task", "generated/train/5",
                    "--json", os.path.join(tmp, "r.json"), "--quiet")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(json.load(open(os.path.join(tmp, "r.json")))["episodes"], 2)

    def test_an_alfred_task_by_ref_and_by_path_is_one_task(self):
        trial = first_alfred_trial()
        if trial is None:
            self.skipTest(f"no ALFRED valid_seen under {ALFRED}")
        ref = "/".join(trial.split(os.sep)[-3:])
        reports = []
        with tempfile.TemporaryDirectory() as tmp:
            for i, name in enumerate((ref, trial, os.path.join(trial, "traj_data.json"))):
                out = os.path.join(tmp, f"{i}.json")
                r = run(SIM, "replay", "--alfred", ALFRED, "--task", name, "--json", out, "--quiet")
                self.assertEqual(r.returncode, 0, f"{name}: {r.stderr}")
                reports.append(json.load(open(out)))
        self.assertEqual([rep["episodes"] for rep in reports], [1, 1, 1])
        self.assertEqual(len({rep["actions"] for rep in reports}), 1)
        # render takes the ref too (it used to take only a path)
        with tempfile.TemporaryDirectory() as out:
            r = run(SIM, "render", "--task", ref, "--alfred", ALFRED, "--out", out, "--egl", "surfaceless")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertTrue(any(f.endswith(".png") for f in os.listdir(out)), os.listdir(out))


class RecordingTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if shutil.which("ffprobe") is None:
            raise unittest.SkipTest("ffprobe is missing (scripts/setup installs ffmpeg)")
        cls.tmp = tempfile.TemporaryDirectory(dir="/tmp")
        ready = os.path.join(cls.tmp.name, "sim.ready")
        cls.sim_log = open(os.path.join(cls.tmp.name, "sim.log"), "w")
        cls.sim = subprocess.Popen([SIM, "serve", "--listen", "127.0.0.1:0", "--platform", "surfaceless",
                                    "--alfred", ALFRED, "--ready-file", ready, "--log-level", "warn"],
                                   stdout=cls.sim_log, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        while not os.path.exists(ready):
            if cls.sim.poll() is not None or time.time() > deadline:
                cls.sim.kill()
                raise RuntimeError("embert-sim did not start")
            time.sleep(0.05)
        cls.address = open(ready).read().split()[0]

    @classmethod
    def tearDownClass(cls):
        cls.sim.terminate()
        cls.sim.wait(timeout=30)
        cls.sim_log.close()
        cls.tmp.cleanup()

    def record(self, views, task="generated/valid_seen/3"):
        out = os.path.join(self.tmp.name, views)
        r = run(EMBERT, "run", "--sim", self.address, "--agent", "expert", "--task", task, "--max-steps", "5",
                "--record", out, "--record-views", views, "--quiet")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        (episode,) = os.listdir(out)
        folder = os.path.join(out, episode)
        self.assertEqual(sorted(os.listdir(folder)), ["episode.mp4", "trajectory.json"])
        steps = len(json.load(open(os.path.join(folder, "trajectory.json")))["trajectory"])
        return os.path.join(folder, "episode.mp4"), steps

    def probe(self, video):
        r = run("ffprobe", "-v", "error", "-count_frames", "-show_entries",
                "stream=codec_name,pix_fmt,width,height,nb_read_frames", "-of", "json", video)
        self.assertEqual(r.returncode, 0, r.stderr)
        (stream,) = json.loads(r.stdout)["streams"]
        return stream

    def check(self, views, width):
        video, steps = self.record(views)
        stream = self.probe(video)
        self.assertEqual(stream["codec_name"], "h264")
        self.assertEqual(stream["pix_fmt"], "yuv420p")
        self.assertEqual((stream["width"], stream["height"]), (width, 384))
        self.assertEqual(int(stream["nb_read_frames"]), steps)
        boxes = top_level_boxes(video)
        self.assertLess(boxes.index("moov"), boxes.index("mdat"), boxes)

    def test_front_view_and_map(self):
        self.check("front", 600)

    def test_all_four_views_and_map(self):
        self.check("all", 1500)


if __name__ == "__main__":
    unittest.main()
