"""`embert eval --shard I/N` and `embert eval-merge` against the real embert-sim (the expert
agent on procedural tasks, whose episodes are deterministic): the merge of a selection's two
shards is the JSON one run over the whole selection writes, timings aside; shards that do not
make one evaluation, and bad --shard values, are refused naming what is wrong. About 20 s."""
import copy
import json
import os
import subprocess
import tempfile
import time
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))
EMBERT = os.path.join(BUILD, "bin", "embert")
# what a run's own timing decides, not its episodes
TIMING = ("wall_s", "steps_per_s", "jobs", "time_ms_per_step")


class EvalShardTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="embert_shard_", dir="/tmp")
        d = cls.tmp.name
        cls.sim = f"unix:{d}/sim.sock"
        cls.log = open(f"{d}/sim.log", "w+")
        cls.proc = subprocess.Popen(
            [os.path.join(BUILD, "bin", "embert-sim"), "serve", "--listen", cls.sim, "--render-threads", "2",
             "--platform", "surfaceless", "--ready-file", f"{d}/ready"],
            stdout=cls.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 60
        while not os.path.exists(f"{d}/ready"):
            if cls.proc.poll() is not None or time.time() > deadline:
                cls.log.seek(0)
                raise RuntimeError(f"embert-sim did not start: {cls.log.read()}")
            time.sleep(0.05)
        cls.whole = cls.eval_json("whole")
        cls.shards = [cls.eval_json(f"shard{i}", "--shard", f"{i}/2") for i in range(2)]

    @classmethod
    def tearDownClass(cls):
        cls.proc.kill()
        cls.proc.wait()
        cls.log.close()
        cls.tmp.cleanup()

    @classmethod
    def eval_json(cls, name, *extra):
        path = os.path.join(cls.tmp.name, f"{name}.json")
        run = subprocess.run([EMBERT, "eval", "--agent", "expert", "--split", "generated/valid_seen",
                              "--limit", "3", "--annotations", "all", "--max-steps", "40", "--jobs", "2",
                              "--sim", cls.sim, "--json", path, *extra],
                             capture_output=True, text=True, timeout=300)
        if run.returncode != 0:
            raise RuntimeError(f"embert eval {' '.join(extra)}: {run.returncode}: {run.stderr}")
        with open(path) as f:
            return path, json.load(f), run.stdout

    def merge(self, *paths):
        out = os.path.join(self.tmp.name, "merged.json")
        run = subprocess.run([EMBERT, "eval-merge", *paths, "--json", out], capture_output=True, text=True)
        if run.returncode != 0:
            return run, None
        with open(out) as f:
            return run, json.load(f)

    def write(self, name, j):
        path = os.path.join(self.tmp.name, name)
        with open(path, "w") as f:
            json.dump(j, f)
        return path

    @staticmethod
    def without_timing(j):
        return {k: v for k, v in j.items() if k not in TIMING}

    def test_shards_split_the_selection(self):
        _, whole, _ = self.whole
        self.assertEqual(whole["shard"], {"index": 0, "count": 1})
        self.assertEqual((whole["selected_tasks"], whole["tasks"]), (3, 3))
        self.assertGreater(whole["episodes"], 3)  # every annotation of each task
        self.assertEqual(whole["errors"], 0)
        tasks = [sorted({d["task_index"] for d in s[1]["episodes_detail"]}) for s in self.shards]
        self.assertEqual(tasks, [[0, 2], [1]])
        for i, (_, j, _) in enumerate(self.shards):
            self.assertEqual(j["shard"], {"index": i, "count": 2})
            self.assertEqual(j["selected_tasks"], 3)

    def test_merge_is_the_whole_run(self):
        run, merged = self.merge(self.shards[1][0], self.shards[0][0])  # in any order
        self.assertEqual(run.returncode, 0, run.stderr)
        _, whole, whole_table = self.whole
        self.assertEqual(self.without_timing(merged), self.without_timing(whole))
        self.assertEqual(merged["jobs"], 4)  # the shards' together
        self.assertEqual(merged["steps"], whole["steps"])
        self.assertEqual(set(merged["time_ms_per_step"]), set(whole["time_ms_per_step"]))
        # the same table, but for the times
        first = lambda table: [l for l in table.splitlines() if "steps/s" not in l and "per step" not in l
                               and not l.startswith("generated/")]
        self.assertEqual(first(run.stdout), first(whole_table))

    def test_shards_that_are_not_one_evaluation_are_refused(self):
        (p0, j0, _), (p1, j1, _) = self.shards
        cases = []
        cases.append(((p0,), f"{p0} is shard 0/2: 2 files make the evaluation, 1 given"))
        cases.append(((p0, p0), f"{p0} and {p0} are both shard 0/2"))
        other = copy.deepcopy(j1)
        other["selection"]["max_steps"] = 50
        cases.append(((p0, self.write("steps.json", other)), "selection = "))
        other = copy.deepcopy(j1)
        other["policy"] = "guided"
        cases.append(((p0, self.write("policy.json", other)),
                      f"policy = \"guided\" but {p0} has \"none\""))
        lacking = copy.deepcopy(j0)
        lacking["episodes_detail"] = [d for d in lacking["episodes_detail"] if d["task_index"] != 2]
        cases.append(((self.write("lacking.json", lacking), p1), "(shard 0/2) lacks task_index 2 of the 3 selected"))
        foreign = copy.deepcopy(j0)
        foreign["episodes_detail"].append(j1["episodes_detail"][0])
        cases.append(((self.write("foreign.json", foreign), p1),
                      "(shard 0/2) holds task_index 1, which is not its shard's"))
        broken = copy.deepcopy(j0)
        del broken["episodes_detail"]
        cases.append(((self.write("broken.json", broken), p1), "episodes_detail is missing or not an array"))
        cases.append(((self.write("text.json", "x"), p1), "split is missing or not a string"))
        for paths, message in cases:
            run, _ = self.merge(*paths)
            self.assertEqual(run.returncode, 1, paths)
            self.assertIn(message, run.stderr, paths)

    def test_bad_shard_values_are_usage_errors(self):
        for value in ("2/2", "0/0", "1", "-1/2", "0/5000", "a/b"):
            run = subprocess.run([EMBERT, "eval", "--agent", "expert", "--sim", self.sim, "--shard", value],
                                 capture_output=True, text=True)
            self.assertEqual(run.returncode, 2, value)
            self.assertIn(f'--shard = "{value}" is not I/N with 0 <= I < N <= 4096', run.stderr)


if __name__ == "__main__":
    unittest.main()
