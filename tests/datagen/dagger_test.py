"""embert dagger (DAgger rollouts through embertd and embert-sim, docs/training.md) with the bundled
model on 3 valid_seen trajectories: labelled by the corrective expert, the model driving only
navigation, beta 1 equal to embert-sim datagen's expert replay, deterministic, seeded, resumable
only by the same run. Starts one embertd and one embert-sim for the whole class."""
import json
import os
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from datagen_test import ALFRED, BUILD, INTERACTIONS, ROOT, datagen, digest, read_shard, train_names  # noqa: E402

EMBERT = os.path.join(BUILD, "bin", "embert")
EMBERTD = os.path.join(BUILD, "bin", "embertd")
SIM = os.path.join(BUILD, "bin", "embert-sim")
MODEL = os.path.join(ROOT, "models", "embert-small")
NAVIGATION = {"MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown"}


class DaggerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        d = cls.tmp.name
        cls.agent, cls.sim = f"unix:{d}/embertd.sock", f"unix:{d}/embert-sim.sock"
        cls.procs = [
            subprocess.Popen([EMBERTD, "--model", MODEL, "--listen", cls.agent, "--threads", "1",
                              "--ready-file", f"{d}/embertd.ready"], stderr=subprocess.DEVNULL),
            subprocess.Popen([SIM, "serve", "--listen", cls.sim, "--alfred", ALFRED, "--render-threads", "2",
                              "--ready-file", f"{d}/sim.ready"], stderr=subprocess.DEVNULL)]
        for ready in ("embertd.ready", "sim.ready"):
            for _ in range(600):
                if os.path.exists(os.path.join(d, ready)):
                    break
                time.sleep(0.1)
        cls.out = os.path.join(d, "p")
        cls.run1 = cls.dagger(cls.out, "--limit", "3", "--shard-size", "2", "--beta", "0.5", "--seed", "3")
        with open(os.path.join(cls.out, "manifest.json")) as f:
            cls.manifest = json.load(f)

    @classmethod
    def tearDownClass(cls):
        for p in cls.procs:
            p.terminate()
            p.wait(timeout=30)
        cls.tmp.cleanup()

    @classmethod
    def dagger(cls, out, *args):
        cmd = [EMBERT, "dagger", "--split", "valid_seen", "--server", cls.agent, "--sim", cls.sim, "--out", out,
               "--quiet", *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300)

    def shards(self, folder):
        with open(os.path.join(folder, "manifest.json")) as f:
            entries = json.load(f)["shards"]
        for entry in entries:
            yield read_shard(os.path.join(folder, entry["file"]))

    def test_rollouts_are_labelled_by_the_expert(self):
        self.assertEqual(self.run1.returncode, 0, self.run1.stderr)
        m = self.manifest
        self.assertEqual(m["policy"], {"model": MODEL, "beta": 0.5, "seed": 3, "preset": "embert"})
        actions = m["actions"]
        stop = actions.index("Stop")
        position, deviations = 0, 0
        for t, meta in self.shards(self.out):
            ts = t["traj_steps"]
            for i, tr in enumerate(json.loads(meta["trajectories"])):
                with open(os.path.join(ALFRED, "json_2.1.0", "valid_seen", tr["name"], "traj_data.json")) as f:
                    gold = json.load(f)
                anns = gold["turk_annotations"]["anns"]
                # one annotation per trajectory, in turn
                self.assertEqual(len(tr["annotations"]), 1)
                self.assertEqual(tr["annotations"][0]["goal"], anns[position % len(anns)]["task_desc"])
                position += 1
                b, e = int(ts[i]), int(ts[i + 1])
                label, done = t["step_action"][b:e], t["step_executed_action"][b:e]
                self.assertGreaterEqual(e - b, len(gold["plan"]["low_actions"]) + 1)
                self.assertEqual((int(label[-1]), int(done[-1])), (stop, stop))
                self.assertFalse(np.any(done[:-1] == stop))
                # the model is carried out only where it chose to navigate
                for k in np.nonzero(label != done)[0]:
                    self.assertIn(actions[int(done[k])], NAVIGATION, f"{tr['name']} step {k}")
                deviations += int(np.sum(label != done))
                # interaction labels name a front-view detection; the instruction never goes back
                for k in range(e - b):
                    if actions[int(label[k])] in INTERACTIONS:
                        self.assertGreaterEqual(int(t["step_object"][b + k]), 0)
                instr = t["step_instr"][b:e].astype(np.int64)
                self.assertTrue(np.all(np.diff(instr) >= 0))
                self.assertEqual(instr[-1], len(anns[0]["high_descs"]))
        self.assertGreater(deviations, 0, "the model never drove")

    def test_beta_one_is_the_expert_replay(self):
        """With the expert carrying out every step, the rollout is the expert's trajectory: the same
        steps, labels and detections as embert-sim datagen renders in process."""
        ref = os.path.join(self.tmp.name, "expert")
        one = os.path.join(self.tmp.name, "beta1")
        self.assertEqual(datagen(ref, "--limit", "3", "--shard-size", "2").returncode, 0)
        r = self.dagger(one, "--limit", "3", "--shard-size", "2", "--beta", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        for (a, _), (b, _) in zip(self.shards(ref), self.shards(one)):
            self.assertEqual(sorted(a), sorted(b))
            for name in a:
                self.assertTrue(np.array_equal(a[name], b[name]), name)

    def test_deterministic_seeded_and_resumed_only_by_the_same_run(self):
        again = os.path.join(self.tmp.name, "again")
        r = self.dagger(again, "--limit", "3", "--shard-size", "2", "--jobs", "2", "--beta", "0.5", "--seed", "3")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(digest(again), digest(self.out))
        other = os.path.join(self.tmp.name, "seed4")
        r = self.dagger(other, "--limit", "3", "--shard-size", "2", "--beta", "0.5", "--seed", "4")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotEqual(digest(other), digest(self.out))
        # another policy setting is another run
        r = self.dagger(self.out, "--limit", "3", "--shard-size", "2", "--beta", "0.25", "--seed", "3")
        self.assertEqual(r.returncode, 2)
        self.assertIn('"policy" is', r.stderr)

    def test_guided_rollouts_run_and_bad_flags_are_refused(self):
        out = os.path.join(self.tmp.name, "guided")
        r = self.dagger(out, "--limit", "1", "--policy", "guided", "--seed", "3")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "manifest.json")) as f:
            self.assertEqual(json.load(f)["policy"]["preset"], "guided")
        bad = os.path.join(self.tmp.name, "bad")
        r = self.dagger(bad, "--limit", "1", "--policy", "clever")
        self.assertEqual(r.returncode, 1)
        self.assertIn('embertd: options.policy = "clever" is not one this server allows', r.stderr)
        r = self.dagger(bad, "--beta", "1.5")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--beta 1.5 is outside [0, 1]", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(bad, "shard-00000.safetensors")))

    def test_train_rollouts_leave_the_development_split_out(self):
        # train index 0 is dev's first: stride 3 rolls out index 3 first; stride 31 is dev's own
        def train_run(out, *args):
            cmd = [EMBERT, "dagger", "--split", "train", "--server", self.agent, "--sim", self.sim, "--out", out,
                   "--quiet", *args]
            return subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        out = os.path.join(self.tmp.name, "train")
        r = train_run(out, "--stride", "3", "--limit", "1", "--beta", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "manifest.json")) as f:
            self.assertEqual(json.load(f)["selection"]["left_out"], "dev")
        (_, meta), = self.shards(out)
        self.assertEqual([t["name"] for t in json.loads(meta["trajectories"])], train_names(3))
        bad = os.path.join(self.tmp.name, "bad-dev")
        r = train_run(bad, "--stride", "31")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--split train --stride 31: no tasks but dev's (--include-dev)", r.stderr)
        r = self.dagger(bad, "--include-dev")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--include-dev: only with --split train, not valid_seen", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(bad, "manifest.json")))


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:])
