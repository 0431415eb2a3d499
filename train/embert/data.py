"""Training data: one or more datagen directories (format "embert-datagen-1", see
docs/training.md) in memory, examples = (trajectory, annotation) pairs, bucketed batches of
10-step segments.

A step's previous action is the action carried out at the step before (step_executed_action):
the expert's own in expert shards, the policy's where a DAgger rollout (datagen --policy) let
the model drive; shards from before that tensor existed carry out their labels.

Object features are computed exactly as model/src/encoder.cc computes them from what the client
sends embertd: the shard's det_box is inclusive pixel indices and the wire box (sim/worker/service/
observation.cc) is x1, y1, x2 + 1, y2 + 1; the box term uses the wire box's area, not the mask's.
Detections are truncated per view to the model's objects_per_view (the first ones, which are the
largest, as client/src/episode_runner.cc FitPanorama does) and laid out in view order in the
model's slots.
"""
import json
import math
import os
import random

import torch

from . import safetensors_io

FORMAT = "embert-datagen-1"
SEGMENT = 10
NUM_VIEWS = 4
_LAYOUT_STEPS = 2048     # steps per _layout chunk (about 100k detection rows)


def read_manifest(data_dir):
    path = os.path.join(data_dir, "manifest.json")
    if not os.path.exists(path):
        raise SystemExit(f"{data_dir!r}: no manifest.json (not a datagen output directory)")
    with open(path) as f:
        m = json.load(f)
    if m.get("format") != FORMAT:
        raise SystemExit(f"{path}: format is {m.get('format')!r}, expected {FORMAT!r}")
    return m


def shard_trajectories(path):
    with open(path, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
    meta = header.get("__metadata__", {})
    if meta.get("format") != FORMAT:
        raise SystemExit(f"{path}: __metadata__ format is {meta.get('format')!r}, expected {FORMAT!r}")
    return json.loads(meta["trajectories"])


_STEP_KEYS = ["step_view_counts", "step_action", "step_object", "step_nav_object", "step_receptacle",
              "step_instr", "step_instr_end", "step_agent_yaw_deg", "step_horizon_deg"]
_DET_KEYS = ["det_features", "det_box", "det_area", "det_class"]


# what every directory of one Dataset must agree on
_SHARED_MANIFEST_KEYS = ["feature_dim", "image_width", "image_height", "view_yaw_offsets_deg", "actions",
                         "classes"]


class MappedRows:
    """Rows of several [n_i, ...] tensors indexed as their concatenation, without copying them:
    the training set keeps its detection features (float16, 512 bytes a row, nearly all of its
    memory) in the shards' read-only file mappings. Those pages are clean and file-backed, so the
    kernel can drop and re-read them under memory pressure instead of killing the process, and
    processes that train on the same shards share one copy. The mappings stay valid while datagen
    writes the same directory (it writes a temporary file and renames it over the shard); a shard
    truncated in place under a running trainer would fault it. Indexing takes an int, a slice or
    a long tensor of global rows (any shape) and returns a new tensor."""

    def __init__(self, parts):
        if not parts:
            raise ValueError("MappedRows needs at least one part")
        self.parts = list(parts)
        self.dtype = self.parts[0].dtype
        sizes = torch.tensor([p.shape[0] for p in self.parts], dtype=torch.long)
        self.starts = torch.cumsum(sizes, 0) - sizes     # first global row of each part
        self.shape = torch.Size([int(sizes.sum())]) + self.parts[0].shape[1:]
        for p in self.parts[1:]:
            if p.shape[1:] != self.parts[0].shape[1:] or p.dtype != self.dtype:
                raise ValueError(f"MappedRows parts differ: {tuple(p.shape)} {p.dtype} against "
                                 f"{tuple(self.parts[0].shape)} {self.dtype}")

    def __len__(self):
        return self.shape[0]

    def __getitem__(self, index):
        if isinstance(index, slice):
            index = torch.arange(self.shape[0])[index]
        elif not isinstance(index, torch.Tensor):
            index = torch.tensor([index], dtype=torch.long)
            return self[index][0]
        rows = index.long().reshape(-1)
        if rows.numel() and (int(rows.min()) < -self.shape[0] or int(rows.max()) >= self.shape[0]):
            raise IndexError(f"row index out of range for {self.shape[0]} rows")
        rows = torch.where(rows < 0, rows + self.shape[0], rows)
        part = torch.searchsorted(self.starts, rows, right=True) - 1
        out = torch.empty((rows.numel(),) + tuple(self.shape[1:]), dtype=self.dtype)
        for i in torch.unique(part).tolist():
            at = (part == i).nonzero().squeeze(1)
            out[at] = self.parts[i][rows[at] - self.starts[i]]
        return out.reshape(tuple(index.shape) + tuple(self.shape[1:]))


class Dataset:
    """All shards of one or more datagen directories, concatenated. Step tensors are indexed by
    global step, detection tensors by global detection row; the features stay float16 and
    mapped (MappedRows)."""

    def __init__(self, data_dirs, tokenizer=None):
        dirs = [data_dirs] if isinstance(data_dirs, str) else list(data_dirs)
        if not dirs:
            raise SystemExit("no datagen directory given")
        self.dir = dirs[0] if len(dirs) == 1 else dirs
        manifests = [read_manifest(d) for d in dirs]
        self.manifest = m = manifests[0]
        for d, other in zip(dirs[1:], manifests[1:]):
            for k in _SHARED_MANIFEST_KEYS:
                if other.get(k) != m.get(k):
                    raise SystemExit(f"{d}: manifest {k!r} is {other.get(k)!r}, {dirs[0]}'s is {m.get(k)!r}")
        self.feature_dim = int(m["feature_dim"])
        self.width, self.height = float(m["image_width"]), float(m["image_height"])
        self.view_yaw = [float(v) for v in m["view_yaw_offsets_deg"]]
        self.actions = list(m["actions"])
        self.classes = list(m["classes"])
        steps = {k: [] for k in _STEP_KEYS + ["step_executed_action"]}
        dets = {k: [] for k in _DET_KEYS}
        step_dets = []
        self.trajectories = []
        t_base = d_base = 0
        for data_dir, sh in [(d, sh) for d, man in zip(dirs, manifests) for sh in man["shards"]]:
            path = os.path.join(data_dir, sh["file"])
            if not os.path.exists(path):
                raise SystemExit(f"{path}: listed in manifest.json but missing")
            # mapped, not read: the small tensors are concatenated below, the features stay mapped
            t, meta = safetensors_io.load_mapped(path)
            trajs = json.loads(meta["trajectories"])
            ts, sd = t["traj_steps"].long(), t["step_dets"].long()
            n_traj, n_steps, n_dets = ts.numel() - 1, sd.numel() - 1, int(sd[-1])
            if len(trajs) != n_traj:
                raise SystemExit(f"{path}: metadata lists {len(trajs)} trajectories, traj_steps {n_traj}")
            if int(ts[-1]) != n_steps or t["det_features"].shape[0] != n_dets:
                raise SystemExit(f"{path}: traj_steps ends at {int(ts[-1])}, step_dets has {n_steps} "
                                 f"steps ending at {n_dets} rows, det_features has {t['det_features'].shape[0]}")
            if t["det_features"].shape[1] != self.feature_dim:
                raise SystemExit(f"{path}: det_features width {t['det_features'].shape[1]} != "
                                 f"manifest feature_dim {self.feature_dim}")
            vc = t["step_view_counts"].long()
            if not torch.equal(vc.sum(1), sd[1:] - sd[:-1]):
                raise SystemExit(f"{path}: step_view_counts do not add up to step_dets")
            for k in _STEP_KEYS:
                steps[k].append(t[k])
            steps["step_executed_action"].append(t.get("step_executed_action", t["step_action"]))
            for k in _DET_KEYS:
                dets[k].append(t[k])
            step_dets.append(sd[:-1] + d_base)
            for i, tr in enumerate(trajs):
                self.trajectories.append({"name": tr["name"], "annotations": tr["annotations"],
                                          "lo": t_base + int(ts[i]), "hi": t_base + int(ts[i + 1])})
            t_base += n_steps
            d_base += n_dets
        if not self.trajectories:
            raise SystemExit(f"{', '.join(dirs)}: no trajectories in their shards")
        self.steps = {k: torch.cat(v) for k, v in steps.items()}
        self.dets = {k: torch.cat(v) for k, v in dets.items() if k != "det_features"}
        self.dets["det_features"] = MappedRows(dets["det_features"])
        self.step_det_lo = torch.cat(step_dets)
        self.num_steps, self.num_dets = t_base, d_base
        self.examples = []
        for ti, tr in enumerate(self.trajectories):
            for ai, ann in enumerate(tr["annotations"]):
                ins = list(ann["instructions"]) + ["stop."]
                self.examples.append({"traj": ti, "ann": ai, "lo": tr["lo"], "len": tr["hi"] - tr["lo"],
                                      "goal": ann["goal"], "instructions": ins})
        if tokenizer is not None:
            self.tokenize(tokenizer)

    def tokenize(self, tokenizer):
        """Encodes every example's (goal, instruction) pairs with `tokenizer` (the batches need
        them); a Dataset loaded without one, e.g. to build the vocabulary from texts(), gets them
        here without reading its shards again."""
        for ex in self.examples:
            ex["tokens"] = [tokenizer.encode_pair(ex["goal"], s) for s in ex["instructions"]]

    def texts(self):
        out = []
        for tr in self.trajectories:
            for ann in tr["annotations"]:
                out.append(ann["goal"])
                out.extend(ann["instructions"])
        return out + ["stop."]

    def step_instruction(self, ex, t):
        """Instruction index of step t (global) for example ex: the shard's high_idx, except that
        the trajectory's final (Stop) step always reads the appended "stop." and an annotation
        with fewer high_descs than subgoals keeps its last one."""
        t, n, last = torch.tensor([[t, len(ex["instructions"]), ex["lo"] + ex["len"] - 1]]).unbind(1)
        return int(self.step_instructions(t, n, last))

    def step_instructions(self, steps, n_instructions, last_step):
        """step_instruction for many steps at once: global steps, and per step its example's
        instruction count and final global step (long tensors of one shape)."""
        ins = torch.minimum(self.steps["step_instr"][steps].long(), n_instructions - 2).clamp_min(0)
        return torch.where(steps == last_step, n_instructions - 1, ins)

    def check_model(self, c):
        if c.visual_feature_dim != self.feature_dim:
            raise SystemExit(f"model visual_feature_dim {c.visual_feature_dim} != data feature_dim {self.feature_dim}")
        if (float(c.image_width), float(c.image_height)) != (self.width, self.height):
            raise SystemExit(f"model image {c.image_width}x{c.image_height} != data "
                             f"{self.width:g}x{self.height:g}")
        if list(c.actions) != self.actions:
            raise SystemExit(f"data actions {self.actions} differ from the model's {c.actions}")

    def _layout(self, c):
        """Per detection row, for config c: its model slot (-1 when the view's cap truncates it)
        and its 8 pose features [sin h, cos h, sin v, box5], computed in double as
        model/src/encoder.cc does, stored as float32. The tables of the last configuration asked
        for (objects_per_view, object_heading, image size) are kept. Computed _LAYOUT_STEPS steps
        at a time: whole-split temporaries (about 250 bytes a row) would leave gigabytes of freed
        but fragmented heap behind the 40 bytes a row that are kept."""
        key = (tuple(c.objects_per_view), c.object_heading, float(c.image_width), float(c.image_height))
        cached = getattr(self, "_layouts", {})
        if key in cached:
            return cached[key]
        self._layouts = {}                      # one config at a time: drop the last one first
        slot = torch.empty(self.num_dets, dtype=torch.long)
        pose = torch.empty(self.num_dets, 8, dtype=torch.float32)
        cap = torch.tensor(c.objects_per_view)
        offset = torch.cumsum(cap, 0) - cap
        view_yaw = torch.tensor(self.view_yaw, dtype=torch.float64)
        w, h = float(c.image_width), float(c.image_height)
        kdeg = math.pi / 180.0
        vc_all = self.steps["step_view_counts"].long()                  # [T, 4]
        row0 = 0
        for s0 in range(0, self.num_steps, _LAYOUT_STEPS):
            s1 = min(s0 + _LAYOUT_STEPS, self.num_steps)
            vc = vc_all[s0:s1]
            counts = vc.reshape(-1)
            n = int(counts.sum())
            rows = slice(row0, row0 + n)
            view = torch.repeat_interleave(torch.arange(NUM_VIEWS).repeat(s1 - s0), counts)  # [n]
            first = torch.cumsum(counts, 0) - counts                    # first row of each (step, view)
            rank = torch.arange(n) - torch.repeat_interleave(first, counts)
            step = torch.repeat_interleave(torch.arange(s0, s1), vc.sum(1))
            slot[rows] = torch.where(rank < cap[view], offset[view] + rank, torch.full_like(rank, -1))
            box = self.dets["det_box"][rows].double()
            x1, y1 = box[:, 0], box[:, 1]
            x2, y2 = box[:, 2] + 1.0, box[:, 3] + 1.0      # the wire box spans the pixels
            cx, cy = (x1 + x2) / 2.0, (y1 + y2) / 2.0
            yaw_deg = c.heading_base_deg(self.steps["step_agent_yaw_deg"][step].float().double())  # wire: floats
            hor_deg = self.steps["step_horizon_deg"][step].float().double()
            yaw = (yaw_deg + view_yaw[view]) * kdeg + torch.atan((cx / w - 0.5) * 2.0)
            pitch = -hor_deg * kdeg + torch.atan((0.5 - cy / h) * 2.0)
            b5 = torch.stack([x1 / w, y1 / h, x2 / w, y2 / h, (x2 - x1) * (y2 - y1) / (w * h)], 1) - 0.5
            b5 = b5 / b5.norm(dim=1, keepdim=True).clamp_min(1e-12)
            pose[rows] = torch.cat([torch.stack([torch.sin(yaw), torch.cos(yaw), torch.sin(pitch)], 1), b5], 1).float()
            row0 += n
        self._layouts = {key: (slot, pose)}     # the pose table is 32 B a row
        return slot, pose

    def object_inputs(self, c, steps, compact=False):
        """For global steps (a list of ints), the model inputs in the model's slot layout: feats
        [n, N, d_f] float32, mask [n, N] (1 real) and cls [n, N] (det_class, -1 empty).
        compact=True puts each step's kept detections first instead (K = the most any step
        keeps; the encoder does not depend on the order of its object rows) and also returns
        slots [n, K], the model slot of each row (-1 empty)."""
        det_slot, pose = self._layout(c)
        n, N, dv = len(steps), c.total_objects, c.visual_feature_dim
        st = torch.as_tensor(steps, dtype=torch.long)
        lo = self.step_det_lo[st]
        cnt = self.steps["step_view_counts"][st].long().sum(1)
        at = torch.repeat_interleave(torch.arange(n), cnt)               # step position of each row
        rows = torch.repeat_interleave(lo - (torch.cumsum(cnt, 0) - cnt), cnt) + torch.arange(int(cnt.sum()))
        keep = det_slot[rows] >= 0
        rows, at = rows[keep], at[keep]
        slots = det_slot[rows]
        if compact:
            kept = torch.bincount(at, minlength=n)
            width = max(int(kept.max()) if n else 0, 1)
            col = torch.arange(rows.numel()) - torch.repeat_interleave(torch.cumsum(kept, 0) - kept, kept)
            slot_t = torch.full((n, width), -1, dtype=torch.long)
            slot_t[at, col] = slots
        else:
            width, col = N, slots
        feats = torch.zeros(n, width, c.object_feature_dim)
        mask = torch.zeros(n, width)
        cls = torch.full((n, width), -1, dtype=torch.long)
        feats[at, col, :dv] = self.dets["det_features"][rows].float()
        feats[at, col, dv:] = pose[rows]
        mask[at, col] = 1.0
        cls[at, col] = self.dets["det_class"][rows].long()
        if compact:
            return feats, mask, cls, slot_t
        return feats, mask, cls

    def batches(self, batch_size, seed, epoch):
        """Example-index batches: examples sorted by length (ties in a seeded random order), cut
        into batches, batch order shuffled with (seed, epoch)."""
        rng = random.Random(seed * 1000003 + epoch)
        order = list(range(len(self.examples)))
        rng.shuffle(order)
        order.sort(key=lambda i: self.examples[i]["len"])
        out = [order[i:i + batch_size] for i in range(0, len(order), batch_size)]
        rng.shuffle(out)
        return out

    def batch_tensors(self, c, idx):
        """Teacher-forcing tensors of a batch of examples: per segment a dict (see train.py)."""
        exs = [self.examples[i] for i in idx]
        B = len(exs)
        T = max(e["len"] for e in exs)
        segs = []
        for s0 in range(0, T, SEGMENT):
            S = min(SEGMENT, T - s0)
            valid = torch.zeros(B, S, dtype=torch.bool)
            step_ids, pos = [], []
            for b, e in enumerate(exs):
                for i in range(S):
                    if s0 + i < e["len"]:
                        valid[b, i] = True
                        step_ids.append(e["lo"] + s0 + i)
                        pos.append(b * S + i)
            # object inputs of the valid rows (in `pos` order = valid.view(-1) order), compact
            feats, mask, cls, slots = self.object_inputs(c, step_ids, compact=True)
            # targets, per valid row (pos) of global step st
            st = torch.tensor(step_ids, dtype=torch.long)
            at = torch.tensor(pos, dtype=torch.long)
            ex_of = at // S
            ex_lo = torch.tensor([e["lo"] for e in exs], dtype=torch.long)[ex_of]
            ex_n = torch.tensor([len(e["instructions"]) for e in exs], dtype=torch.long)[ex_of]
            ex_last = ex_lo + torch.tensor([e["len"] for e in exs], dtype=torch.long)[ex_of] - 1
            steps = self.steps
            act = steps["step_action"].long()
            done = steps["step_executed_action"].long()
            n_dets = steps["step_view_counts"][st].long().sum(1)
            det_slot = self._layout(c)[0]

            def slot_of(rel):
                ok = (rel >= 0) & (rel < n_dets)
                sl = det_slot[(self.step_det_lo[st] + rel.clamp_min(0)).clamp_max(self.num_dets - 1)]
                return torch.where(ok & (sl >= 0), sl, torch.full_like(sl, -100))

            action = torch.full((B * S,), -100, dtype=torch.long)
            action[at] = act[st]
            prev = torch.full((B * S,), c.num_actions, dtype=torch.long)
            prev[at] = torch.where(st > ex_lo, done[(st - 1).clamp_min(0)], prev[at])
            obj = torch.full((B * S,), -100, dtype=torch.long)
            o = steps["step_object"][st].long()
            front = steps["step_view_counts"][st, 0].long().clamp_max(c.objects_per_view[0])
            obj[at] = torch.where((o >= 0) & (o < front), o, torch.full_like(o, -100))
            nav = torch.full((B * S,), -100, dtype=torch.long)
            nav[at] = slot_of(steps["step_nav_object"][st].long())
            recp = torch.full((B * S,), -100, dtype=torch.long)
            recp[at] = slot_of(steps["step_receptacle"][st].long())
            inst_end = torch.zeros(B * S)
            inst_end[at] = steps["step_instr_end"][st].float()
            ins = self.step_instructions(st, ex_n, ex_last)
            lang = torch.zeros(B * S, dtype=torch.long)
            keys = {}
            lang_tokens = []
            for k, b, i in zip(pos, ex_of.tolist(), ins.tolist()):
                key = (idx[b], i)
                if key not in keys:
                    keys[key] = len(lang_tokens)
                    lang_tokens.append(exs[b]["tokens"][i])
                lang[k] = keys[key]
            L = max(len(ids) for ids, _ in lang_tokens)
            ids = torch.zeros(len(lang_tokens), L, dtype=torch.long)
            types = torch.zeros(len(lang_tokens), L, dtype=torch.long)
            lengths = torch.zeros(len(lang_tokens), dtype=torch.long)
            for j, (a, ty) in enumerate(lang_tokens):
                ids[j, :len(a)] = torch.tensor(a)
                types[j, :len(ty)] = torch.tensor(ty)
                lengths[j] = len(a)
            segs.append({"B": B, "S": S, "t0": s0, "valid": valid.view(-1), "feats": feats, "mask": mask,
                         "cls": cls, "slots": slots, "action": action, "prev_action": prev, "object": obj, "nav": nav,
                         "receptacle": recp, "instr_end": inst_end, "lang": lang, "ids": ids,
                         "types": types, "lengths": lengths})
        return segs
