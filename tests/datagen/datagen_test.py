"""embert-sim datagen on 3 valid_seen trajectories with the real renderer: the
shards read back with an independent numpy reader and checked against the
format (docs/training.md) and the trajectories' traj_data.json (the DAgger
rollouts of `embert dagger`: dagger_test.py)."""
import hashlib
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))
SIM = os.path.join(BUILD, "bin", "embert-sim")
ALFRED = os.environ.get("EMBERT_ALFRED_DIR") or os.path.join(ROOT, "data", "alfred")
DTYPES = {"I32": np.int32, "I16": np.int16, "U8": np.uint8, "F32": np.float32, "F16": np.float16}
INTERACTIONS = {"PickupObject", "PutObject", "OpenObject", "CloseObject", "ToggleObjectOn",
                "ToggleObjectOff", "SliceObject"}


def read_shard(path):
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__")
    out = {}
    for name, info in header.items():
        b, e = info["data_offsets"]
        out[name] = np.frombuffer(data[8 + n + b:8 + n + e], dtype=DTYPES[info["dtype"]]).reshape(info["shape"])
    return out, meta


def datagen(out, *args):
    cmd = [SIM, "datagen", "--split", "valid_seen", "--alfred", ALFRED, "--out", out, "--quiet", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def digest(folder):
    out = {}
    for f in sorted(os.listdir(folder)):
        if f.endswith(".safetensors"):
            with open(os.path.join(folder, f), "rb") as fh:
                out[f] = hashlib.sha256(fh.read()).hexdigest()
    return out


class DatagenTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = os.path.join(cls.tmp.name, "a")
        cls.run1 = datagen(cls.out, "--limit", "3", "--shard-size", "2", "--jobs", "1")
        with open(os.path.join(cls.out, "manifest.json")) as f:
            cls.manifest = json.load(f)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_run_and_manifest(self):
        self.assertEqual(self.run1.returncode, 0, self.run1.stderr)
        m = self.manifest
        self.assertEqual(m["format"], "embert-datagen-1")
        self.assertEqual(m["total_trajectories_selected"], 3)
        self.assertEqual([s["file"] for s in m["shards"]],
                         ["shard-00000.safetensors", "shard-00001.safetensors"])
        self.assertEqual(len(m["actions"]), 13)
        self.assertEqual(m["actions"][-1], "Stop")
        self.assertEqual(m["classes"][0], "")
        self.assertEqual(sum(s["trajectories"] + s["dropped"] for s in m["shards"]), 3)
        self.assertEqual(len(m["dropped"]), sum(s["dropped"] for s in m["shards"]))

    def test_shards(self):
        m = self.manifest
        actions = m["actions"]
        kept = 0
        for entry in m["shards"]:
            t, meta = read_shard(os.path.join(self.out, entry["file"]))
            self.assertEqual(meta["format"], "embert-datagen-1")
            trajs = json.loads(meta["trajectories"])
            n, steps, dets = entry["trajectories"], entry["steps"], entry["detections"]
            kept += n
            self.assertEqual(len(trajs), n)
            # offsets consistent
            ts, sd, vc = t["traj_steps"], t["step_dets"], t["step_view_counts"].astype(np.int64)
            self.assertEqual(ts.shape, (n + 1,))
            self.assertEqual((ts[0], ts[-1]), (0, steps))
            self.assertTrue(np.all(np.diff(ts) > 0))
            self.assertEqual(sd.shape, (steps + 1,))
            self.assertEqual((sd[0], sd[-1]), (0, dets))
            self.assertTrue(np.array_equal(np.diff(sd), vc.sum(axis=1)))
            self.assertTrue(np.all(vc <= np.array(m["max_detections_per_view"])))
            for name in ("step_action", "step_object", "step_nav_object", "step_receptacle", "step_instr",
                         "step_instr_end", "step_agent_yaw_deg", "step_horizon_deg"):
                self.assertEqual(t[name].shape, (steps,), name)
            self.assertEqual(t["det_features"].shape, (dets, m["feature_dim"]))
            self.assertTrue(np.all(np.isfinite(t["det_features"].astype(np.float32))))
            self.assertGreater(float(np.abs(t["det_features"].astype(np.float32)).sum()), 0.0)
            box = t["det_box"].astype(np.int64)
            self.assertTrue(np.all((box[:, 0] <= box[:, 2]) & (box[:, 1] <= box[:, 3])))
            self.assertTrue(np.all((box >= 0) & (box < 300)))
            self.assertTrue(np.all(t["det_area"] > 0))
            self.assertTrue(np.all(t["det_area"] <= (box[:, 2] - box[:, 0] + 1) * (box[:, 3] - box[:, 1] + 1)))
            self.assertTrue(np.all(t["det_class"] > 0))
            for i, tr in enumerate(trajs):
                with open(os.path.join(ALFRED, "json_2.1.0", "valid_seen", tr["name"], "traj_data.json")) as f:
                    gold = json.load(f)
                low = gold["plan"]["low_actions"]
                b, e = int(ts[i]), int(ts[i + 1])
                self.assertEqual(e - b, len(low) + 1, tr["name"])
                # every annotation, in order
                anns = gold["turk_annotations"]["anns"]
                self.assertEqual(len(tr["annotations"]), len(anns))
                self.assertEqual([a["goal"] for a in tr["annotations"]], [a["task_desc"] for a in anns])
                self.assertEqual(tr["annotations"][-1]["instructions"], anns[-1]["high_descs"])
                self.assertEqual(tr["task_type"], gold["task_type"])
                self.assertEqual(tr["scene"], gold["scene"]["scene_num"])
                act = t["step_action"][b:e]
                # one Stop per trajectory, at the end
                self.assertEqual(int(act[-1]), actions.index("Stop"))
                self.assertFalse(np.any(act[:-1] == actions.index("Stop")))
                instr = t["step_instr"][b:e].astype(np.int64)
                n_instr = len(anns[0]["high_descs"])
                self.assertTrue(np.all(np.diff(instr) >= 0))
                self.assertEqual(list(instr[:-1]), [a["high_idx"] for a in low])
                self.assertEqual(instr[-1], n_instr)
                ends = t["step_instr_end"][b:e]
                self.assertEqual(list(ends[:-1]), list((np.diff(instr) > 0).astype(np.uint8)))
                self.assertEqual(ends[-1], 0)
                nav_labels = 0
                for k, a in enumerate(low):
                    s = b + k
                    name = a["api_action"]["action"]
                    self.assertEqual(actions[int(act[k])], name.split("_")[0] if "_" in name else name)
                    obj = int(t["step_object"][s])
                    if name in INTERACTIONS:
                        gid = a["api_action"]["receptacleObjectId" if name == "PutObject" else "objectId"]
                        parts = gid.split("|")
                        cls = parts[4].split("_")[0] if len(parts) == 5 else parts[0]
                        self.assertGreaterEqual(obj, 0, f"{tr['name']} step {k} {name} {gid}")
                        self.assertLess(obj, int(vc[s, 0]), "interaction target outside the front view")
                        self.assertEqual(m["classes"][int(t["det_class"][int(sd[s]) + obj])], cls,
                                         f"{tr['name']} step {k}")
                        self.assertEqual(int(t["step_nav_object"][s]), -1)
                    else:
                        self.assertEqual(obj, -1)
                        nav = int(t["step_nav_object"][s])
                        self.assertLess(nav, int(sd[s + 1] - sd[s]))
                        nav_labels += nav >= 0
                    rec = int(t["step_receptacle"][s])
                    self.assertLess(rec, int(sd[s + 1] - sd[s]))
                self.assertGreater(nav_labels, 0, "no navigation step sees its target")
                self.assertEqual([int(t[x][e - 1]) for x in ("step_object", "step_nav_object", "step_receptacle")],
                                 [-1, -1, -1])
                yaw = t["step_agent_yaw_deg"][b:e]
                hor = t["step_horizon_deg"][b:e]
                self.assertEqual(hor[0], gold["scene"]["init_action"]["horizon"])
                self.assertTrue(np.all(np.mod(yaw, 90) == 0))
                self.assertTrue(np.all((hor >= -30) & (hor <= 60)))
        self.assertEqual(kept + len(m["dropped"]), 3)

    def test_served_observations_equal_the_shards(self):
        """The panoramas `embert-sim serve` sends along the expert path (what embertd gets at run
        time) hold the detections datagen stored for the same steps (what the trainer learns
        from): the same counts per view, boxes (shard boxes inclusive, wire boxes exclusive),
        features (stored as fp16), yaw and horizon, and the expert takes the stored actions."""
        sys.path.insert(0, os.path.join(ROOT, "tests"))
        from grpc_stubs import generate_stubs
        import grpc
        m = self.manifest
        entry = m["shards"][0]
        t, meta = read_shard(os.path.join(self.out, entry["file"]))
        tr = json.loads(meta["trajectories"])[0]
        ts, sd, vc = t["traj_steps"], t["step_dets"], t["step_view_counts"].astype(np.int64)
        with tempfile.TemporaryDirectory(dir="/tmp") as tmp:
            generate_stubs(tmp, "embert/v1/sim.proto")
            from embert.v1 import sim_pb2, sim_pb2_grpc
            sock, ready = os.path.join(tmp, "sim.sock"), os.path.join(tmp, "ready")
            with open(os.path.join(tmp, "sim.log"), "w+") as log:
                server = subprocess.Popen([SIM, "serve", "--listen", "unix:" + sock, "--alfred", ALFRED,
                                           "--platform", "surfaceless", "--ready-file", ready],
                                          stdout=log, stderr=subprocess.STDOUT)
                try:
                    for _ in range(1500):
                        if os.path.exists(ready) or server.poll() is not None:
                            break
                        time.sleep(0.02)
                    self.assertTrue(os.path.exists(ready), "embert-sim serve did not start")
                    with grpc.insecure_channel("unix:" + sock) as channel:
                        sim = sim_pb2_grpc.SimulatorStub(channel)
                        ep = sim.CreateEpisode(sim_pb2.CreateEpisodeRequest(
                            task=sim_pb2.TaskRef(alfred="valid_seen/" + tr["name"])))
                        obs = ep.observation
                        for s in range(int(ts[0]), int(ts[1])):
                            k = s - int(ts[0])
                            pano = obs.panorama
                            self.assertEqual([len(v.detections) for v in pano.views], list(vc[s]), f"step {k}")
                            served = [d for v in pano.views for d in v.detections]
                            box = t["det_box"][int(sd[s]):int(sd[s + 1])].astype(np.float32) + [0, 0, 1, 1]
                            got = np.array([[d.box.x1, d.box.y1, d.box.x2, d.box.y2] for d in served],
                                           dtype=np.float32).reshape(-1, 4)
                            np.testing.assert_array_equal(got, box, err_msg=f"boxes, step {k}")
                            feat = np.array([list(d.features) for d in served], dtype=np.float32)
                            stored = t["det_features"][int(sd[s]):int(sd[s + 1])]
                            np.testing.assert_array_equal(feat.astype(np.float16).reshape(stored.shape), stored,
                                                          err_msg=f"features, step {k}")
                            self.assertEqual(pano.agent_yaw_deg, float(t["step_agent_yaw_deg"][s]), f"step {k}")
                            self.assertEqual(pano.camera_horizon_deg, float(t["step_horizon_deg"][s]), f"step {k}")
                            nxt = sim.GetExpertAction(sim_pb2.GetExpertActionRequest(episode_id=ep.episode_id))
                            self.assertEqual(nxt.action_name, m["actions"][int(t["step_action"][s])], f"step {k}")
                            out = sim.Act(sim_pb2.ActRequest(episode_id=ep.episode_id, action=nxt.action,
                                                             object_id=nxt.object_id))
                            self.assertTrue(out.result.success, f"step {k}: {out.result.error_message}")
                            if out.done:
                                self.assertEqual(s, int(ts[1]) - 1, "the episode ended early")
                                break
                            obs = out.observation
                        self.assertTrue(out.done and out.metrics.success)
                finally:
                    server.terminate()
                    server.wait(timeout=30)

    def test_resume_writes_nothing(self):
        before = {f: os.stat(os.path.join(self.out, f)).st_mtime_ns for f in os.listdir(self.out)}
        r = datagen(self.out, "--limit", "3", "--shard-size", "2", "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("nothing written", r.stdout)
        shards = {f: t for f, t in before.items() if f.endswith(".safetensors")}
        self.assertEqual({f: os.stat(os.path.join(self.out, f)).st_mtime_ns for f in shards}, shards)

    def test_resume_renders_only_missing_shard_and_is_deterministic(self):
        other = os.path.join(self.tmp.name, "b")
        r = datagen(other, "--limit", "3", "--shard-size", "2", "--jobs", "2")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(digest(other), digest(self.out))  # same selection, other thread count
        os.remove(os.path.join(other, "shard-00001.safetensors"))
        r = datagen(other, "--limit", "3", "--shard-size", "2", "--jobs", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("1 shards written, 1 already there", r.stdout)
        self.assertEqual(digest(other), digest(self.out))

    def test_other_run_in_same_folder_refused(self):
        r = datagen(self.out, "--limit", "3", "--shard-size", "3")
        self.assertEqual(r.returncode, 2)
        self.assertIn('"shard_size" is 2, this run\'s is 3', r.stderr)

    def test_named_tasks(self):
        # --task as every command takes it; the split still names the data set
        out = os.path.join(self.tmp.name, "named")
        r = datagen(out, "--task", "generated/valid_seen/3")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "manifest.json")) as f:
            manifest = json.load(f)
        self.assertEqual((manifest["source"], manifest["tasks"]), ("tasks", ["generated/valid_seen/3"]))
        self.assertEqual(manifest["total_trajectories_selected"], 1)
        r = datagen(os.path.join(self.tmp.name, "bad"), "--task", "valid_seen/two-parts")
        self.assertEqual(r.returncode, 2)
        self.assertIn('--task = "valid_seen/two-parts" is not <split>/<task>/<trial>', r.stderr)

    def test_bad_flags(self):
        for args, message in ((["--jobs", "0"], "--jobs 0 is outside [1, 64]"),
                              (["--stride", "0"], "--stride 0 is outside [1, 1000000]"),
                              (["--shard-size", "0"], "--shard-size 0 is outside [1, 100000]"),
                              (["--limit", "-1"], "--limit -1 is negative"),
                              (["--egl", "x11"], "--egl")):
            r = datagen(os.path.join(self.tmp.name, "bad"), *args)
            self.assertEqual(r.returncode, 2, args)
            self.assertIn(message, r.stderr, args)
        r = subprocess.run([SIM, "datagen", "--split", "test", "--out", os.path.join(self.tmp.name, "bad")],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 2)
        self.assertIn('--split "test" is not one of train, valid_seen, valid_unseen, dev', r.stderr)
        r = subprocess.run([SIM, "datagen", "--split", "valid_seen", "--alfred", "/nonexistent", "--out",
                            os.path.join(self.tmp.name, "bad")], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 2)
        self.assertIn("does not exist", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp.name, "bad", "manifest.json")))


def train_names(*indices):
    """Train's trajectories at `indices` of its sorted list, as shard metadata names them."""
    root = os.path.join(ALFRED, "json_2.1.0", "train")
    names = sorted(f"{t}/{r}" for t in os.listdir(root) for r in os.listdir(os.path.join(root, t))
                   if os.path.isfile(os.path.join(root, t, r, "traj_data.json")))
    return [names[i] for i in indices]


class DevSplitTest(unittest.TestCase):
    """The development split (every 31st train trajectory) by name, and train runs without it:
    one rendered trajectory each."""

    def run_datagen(self, out, split, *args):
        cmd = [SIM, "datagen", "--split", split, "--alfred", ALFRED, "--out", out, "--quiet", *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=120)

    def names(self, out):
        with open(os.path.join(out, "manifest.json")) as f:
            m = json.load(f)
        _, meta = read_shard(os.path.join(out, m["shards"][0]["file"]))
        return m, [t["name"] for t in json.loads(meta["trajectories"])]

    def test_train_leaves_dev_out_and_dev_is_named(self):
        with tempfile.TemporaryDirectory() as tmp:
            # train index 0 is dev's first: stride 3 takes index 3 first
            r = self.run_datagen(os.path.join(tmp, "t"), "train", "--stride", "3", "--limit", "1")
            self.assertEqual(r.returncode, 0, r.stderr)
            m, names = self.names(os.path.join(tmp, "t"))
            self.assertEqual(names, train_names(3))
            self.assertEqual(m["selection"]["left_out"], "dev")
            r = self.run_datagen(os.path.join(tmp, "d"), "dev", "--stride", "2", "--limit", "1", "--shard-size", "1")
            self.assertEqual(r.returncode, 0, r.stderr)
            m, names = self.names(os.path.join(tmp, "d"))
            self.assertEqual(names, train_names(0))
            self.assertEqual((m["split"], m["selection"]), ("dev", {"stride": 2, "limit": 1, "generated": 0,
                                                                     "seed": 0}))
            # a stride of dev's own selects nothing from train
            r = self.run_datagen(os.path.join(tmp, "x"), "train", "--stride", "31")
            self.assertEqual(r.returncode, 2)
            self.assertIn("--split train --stride 31 selects only dev's trajectories (--include-dev)", r.stderr)
            for split, args, message in (("valid_seen", ["--include-dev"], "--include-dev: only with --split train"),
                                         ("dev", ["--generated", "2"], "--split dev: ALFRED's only")):
                r = self.run_datagen(os.path.join(tmp, "x"), split, *args)
                self.assertEqual(r.returncode, 2, args)
                self.assertIn(message, r.stderr, args)
            self.assertFalse(os.path.exists(os.path.join(tmp, "x")))


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + sys.argv[1:])
