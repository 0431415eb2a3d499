"""The trainer (train/embert/train.py, data.py) on synthetic datagen shards: the batched segment
forward equals step-by-step inference, no gradient crosses a segment boundary, loss falls, runs
are deterministic and resumable, and an exported model gives the same outputs in C++."""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "train"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from embert import data as data_mod, safetensors_io, tags, train  # noqa: E402
from embert.agent import ReferenceSession  # noqa: E402
from embert.data import Dataset  # noqa: E402
from embert.features import object_features  # noqa: E402
from embert.model import EmBERT, init_weights, random_init  # noqa: E402
from embert.model_folder import load_folder  # noqa: E402
from embert.tokenizer import Tokenizer  # noqa: E402
from embert.vocab import build, write  # noqa: E402
from shard_writer import write_dataset  # noqa: E402

torch.set_num_threads(1)


def args(data, out, **kw):
    a = train.parser().parse_args(["--data", data, "--out", out, "--size", "tiny", "--batch", "3",
                                   "--lr", "3e-3", "--threads", "1", "--log-every", "0"])
    for k, v in kw.items():
        setattr(a, k, v)
    return a


class Fixture(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.data = os.path.join(cls.tmp.name, "data")
        write_dataset(cls.data, n_traj=5, shard_size=2, min_len=12, max_len=26)
        vocab = build(Dataset(cls.data).texts(), 200)
        cls.vocab_path = os.path.join(cls.tmp.name, "vocab.txt")
        write(vocab, cls.vocab_path)
        cls.tok = Tokenizer(cls.vocab_path, 96)
        cls.ds = Dataset(cls.data, cls.tok)
        cls.c = train.sized("tiny", len(vocab), cls.ds.feature_dim, len(cls.ds.classes))
        cls.c.objects_per_view = [3, 2, 2, 1]   # fewer than the data has: truncation

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def model(self, seed=3):
        m = EmBERT(self.c)
        random_init(m, seed)
        return m


class DataTest(Fixture):
    def test_examples_and_features_match_inference(self):
        ds, c = self.ds, self.c
        self.assertEqual(len(ds.examples), 10)           # 5 trajectories x 2 annotations
        self.assertEqual(ds.examples[0]["instructions"][-1], "stop.")
        # every step's object input equals features.py (what model/ and embertd compute) on the
        # wire boxes (inclusive box + 1), truncated per view to objects_per_view, largest first
        for t in range(0, ds.num_steps, 7):
            feats, mask, _ = ds.object_inputs(c, [t])
            lo = int(ds.step_det_lo[t])
            views = []
            for v, n in enumerate(ds.steps["step_view_counts"][t].tolist()):
                dets = []
                for j in range(min(n, c.objects_per_view[v])):
                    b = ds.dets["det_box"][lo + j].float() + torch.tensor([0.0, 0.0, 1.0, 1.0])
                    dets.append((b, ds.dets["det_features"][lo + j].float()))
                lo += n
                views.append(dets)
            ref, ref_mask = object_features(c, views, float(ds.steps["step_agent_yaw_deg"][t]),
                                            float(ds.steps["step_horizon_deg"][t]))
            self.assertTrue(torch.equal(mask[0], ref_mask))
            self.assertLess((feats[0] - ref).abs().max().item(), 1e-6)

    def test_batches_are_deterministic_and_bucketed(self):
        a = self.ds.batches(3, 7, 0)
        self.assertEqual(a, self.ds.batches(3, 7, 0))
        self.assertNotEqual(a, self.ds.batches(3, 7, 1))
        self.assertEqual(sorted(i for b in a for i in b), list(range(len(self.ds.examples))))
        # a batch holds examples adjacent in length order
        runs = sorted(sorted(self.ds.examples[i]["len"] for i in b) for b in a)
        flat = [n for r in runs for n in r]
        self.assertEqual(flat, sorted(flat))

    def test_several_directories_and_the_executed_previous_action(self):
        """Dataset over two directories = their trajectories end to end; a step's previous action
        is the one carried out at the step before (step_executed_action, DAgger rollouts), and the
        label when a shard has no such tensor."""
        d = os.path.join(self.tmp.name, "dagger")
        write_dataset(d, n_traj=3, shard_size=2, seed=5, min_len=12, max_len=20, executed=True)
        both = Dataset([self.data, d], self.tok)
        alone = Dataset(d, self.tok)
        self.assertEqual(len(both.trajectories), len(self.ds.trajectories) + len(alone.trajectories))
        self.assertEqual(both.num_steps, self.ds.num_steps + alone.num_steps)
        self.assertTrue(torch.equal(both.steps["step_action"][self.ds.num_steps:], alone.steps["step_action"]))
        self.assertTrue(torch.equal(both.steps["step_executed_action"][:self.ds.num_steps],
                                    self.ds.steps["step_action"]))
        done = alone.steps["step_executed_action"].long()
        self.assertGreater(int((done != alone.steps["step_action"].long()).sum()), 3)
        idx = list(range(len(alone.examples)))
        segs = alone.batch_tensors(self.c, idx)
        S = segs[0]["S"]
        for b, e in enumerate(alone.examples):
            for i in range(1, min(e["len"], S)):
                self.assertEqual(int(segs[0]["prev_action"][b * S + i]), int(done[e["lo"] + i - 1]))
            self.assertEqual(int(segs[0]["prev_action"][b * S]), self.c.num_actions)   # START
        # the bigram baseline reads the same previous actions
        pol = train.previous_action_bigram(alone, self.c.num_actions)
        prev, a = next(train._gold_transitions(alone, self.c.num_actions))
        e = alone.examples[0]
        self.assertTrue(torch.equal(prev[1:], done[e["lo"]:e["lo"] + e["len"] - 1]))
        self.assertEqual(pol.shape, (self.c.num_actions + 1,))
        # directories that disagree are refused by name
        other = os.path.join(self.tmp.name, "other-features")
        write_dataset(other, n_traj=2, feature_dim=8)
        with self.assertRaises(SystemExit) as err:
            Dataset([self.data, other])
        self.assertIn("'feature_dim' is 8", str(err.exception))

    def test_subset_of_shards(self):
        from embert.subset import make_subset
        sub = os.path.join(self.tmp.name, "sub")
        kept = make_subset(self.data, sub, lambda k: k % 2 == 1)
        self.assertEqual([s["index"] for s in kept], [1])
        ds = Dataset(sub)
        self.assertEqual([t["name"] for t in ds.trajectories], [t["name"] for t in self.ds.trajectories[2:4]])
        with self.assertRaises(SystemExit) as e:
            make_subset(self.data, os.path.join(self.tmp.name, "none"), lambda k: False)
        self.assertIn("no shard is selected", str(e.exception))

    def test_tokenize_after_loading_equals_loading_with_the_tokenizer(self):
        ds = Dataset(self.data)
        self.assertNotIn("tokens", ds.examples[0])
        ds.tokenize(self.tok)
        self.assertEqual([e["tokens"] for e in ds.examples], [e["tokens"] for e in self.ds.examples])

    def test_layout_in_chunks_is_the_layout_in_one(self):
        """The slot and pose tables are computed a few steps at a time (data._LAYOUT_STEPS); chunks
        that end inside a trajectory and one chunk for all steps give the same tables, bit for bit."""
        saved = data_mod._LAYOUT_STEPS
        try:
            data_mod._LAYOUT_STEPS = self.ds.num_steps + 1
            slot, pose = Dataset(self.data)._layout(self.c)
            for steps in (1, 7):
                data_mod._LAYOUT_STEPS = steps
                s, p = Dataset(self.data)._layout(self.c)
                self.assertTrue(torch.equal(s, slot), steps)
                self.assertTrue(torch.equal(p, pose), steps)
        finally:
            data_mod._LAYOUT_STEPS = saved
        self.assertTrue(bool((slot == -1).any()), "the fixture truncates some views")
        self.assertEqual(tuple(pose.shape), (self.ds.num_dets, 8))

    def test_features_stay_mapped_and_index_as_their_concatenation(self):
        """The detection features are not copied out of the shards: they index as one tensor
        (ints, slices, long tensors of any shape, negative rows, rows across shard boundaries)
        with the same values torch.cat of the shards' tensors gives."""
        feats = self.ds.dets["det_features"]
        self.assertIsInstance(feats, data_mod.MappedRows)
        self.assertGreater(len(feats.parts), 1, "the fixture has several shards")
        whole = torch.cat(feats.parts)
        self.assertEqual(feats.shape, whole.shape)
        self.assertEqual(feats.dtype, whole.dtype)
        n = whole.shape[0]
        edge = int(feats.starts[1])                      # first row of the second shard
        rows = torch.tensor([edge, edge - 1, 0, n - 1, edge, -1, -n])
        self.assertTrue(torch.equal(feats[rows], whole[rows]))
        self.assertTrue(torch.equal(feats[rows.reshape(7, 1)], whole[rows.reshape(7, 1)]))
        self.assertTrue(torch.equal(feats[edge - 2:edge + 3], whole[edge - 2:edge + 3]))
        self.assertTrue(torch.equal(feats[edge], whole[edge]))
        self.assertTrue(torch.equal(feats[torch.tensor([], dtype=torch.long)], whole[:0]))
        for bad in (n, -n - 1):
            with self.assertRaises(IndexError):
                feats[torch.tensor([bad])]

    def test_mapped_rows_skip_empty_parts_and_refuse_mismatched_ones(self):
        parts = [torch.arange(6.).reshape(2, 3), torch.empty(0, 3), torch.arange(6., 15.).reshape(3, 3)]
        rows = data_mod.MappedRows(parts)
        self.assertTrue(torch.equal(rows[torch.arange(5)], torch.arange(15.).reshape(5, 3)))
        with self.assertRaises(ValueError):
            data_mod.MappedRows([torch.zeros(2, 3), torch.zeros(2, 4)])
        with self.assertRaises(ValueError):
            data_mod.MappedRows([])

    def test_bad_directory_is_refused_by_name(self):
        with self.assertRaises(SystemExit) as e:
            Dataset(os.path.join(self.tmp.name, "nowhere"))
        self.assertIn("manifest.json", str(e.exception))


class SegmentTest(Fixture):
    def longest_example(self):
        i = max(range(len(self.ds.examples)), key=lambda j: self.ds.examples[j]["len"])
        return i, self.ds.examples[i]

    def reference_steps(self, m, ex, gold_previous_action):
        """ReferenceSession's outputs over an example's steps with the gold instruction; the
        previous action is the gold one, or the session's own argmax (as embertd)."""
        ds = self.ds
        s = ReferenceSession(m, self.tok, ex["goal"], ex["instructions"][:-1])
        r_ks = m.decoder_r_ks()
        for i in range(ex["len"]):
            t = ex["lo"] + i
            s.instruction = ds.step_instruction(ex, t)
            feats, mask, _ = ds.object_inputs(self.c, [t])
            yield s.step(feats[0], mask[0], r_ks)
            if gold_previous_action:
                s.prev_action = int(ds.steps["step_action"][t])

    def test_segment_forward_equals_reference_session(self):
        """Teacher-forced segments == ReferenceSession step by step (gold instruction and previous
        action fed in), across segment boundaries and memory wrap (mem_len 4 < 10-step segments)."""
        m = self.model()
        m.eval()
        ds, c = self.ds, self.c
        ex_i, ex = self.longest_example()
        self.assertGreater(ex["len"], 20)
        with torch.no_grad():
            outs = []
            mem = train.zero_memory(m, 1)
            for seg in ds.batch_tensors(c, [ex_i]):
                o, _, mem = train.segment_forward(m, seg, mem, self.tok.cls)
                outs.append(o)
            got = {k: torch.cat([o[k] for o in outs]) for k in outs[0]}
            for i, ref in enumerate(self.reference_steps(m, ex, gold_previous_action=True)):
                for k in ("action_logits", "object_logits", "receptacle_logits", "next_instruction_logit", "state"):
                    a, b = got[k][i], ref[k]
                    fin = torch.isfinite(b)
                    self.assertTrue(torch.equal(fin, torch.isfinite(a)), f"{k} step {i}")
                    self.assertLess((a[fin] - b[fin]).abs().max().item(), 1e-5, f"{k} step {i}")

    def test_masked_empty_memory_equals_reference_session(self):
        """decoder_mask_empty_memory: teacher-forced segments == ReferenceSession again (the mask
        covers the zero memory of the first mem_len steps, then nothing), and the first steps
        differ from the unmasked decoder's, the later ones do not."""
        import copy
        c = copy.deepcopy(self.c)
        c.decoder_mask_empty_memory = True
        masked, plain = EmBERT(c), self.model()
        random_init(masked, 3)
        masked.eval()
        plain.eval()
        ex_i, ex = self.longest_example()
        with torch.no_grad():
            got = {}
            for name, m in (("masked", masked), ("plain", plain)):
                outs, mem = [], train.zero_memory(m, 1)
                for seg in self.ds.batch_tensors(c, [ex_i]):
                    o, _, mem = train.segment_forward(m, seg, mem, self.tok.cls)
                    outs.append(o["action_logits"])
                got[name] = torch.cat(outs)
            ref = torch.stack([o["action_logits"] for o in self.reference_steps(masked, ex, gold_previous_action=True)])
        self.assertLess((got["masked"] - ref).abs().max().item(), 1e-5)
        M = c.decoder_mem_len
        self.assertGreater((got["masked"][:M - 1] - got["plain"][:M - 1]).abs().max().item(), 1e-4)
        self.assertLess((got["masked"][2 * M:] - got["plain"][2 * M:]).abs().max().item(), 1e-5)

    def test_actor_reading_the_target_equals_reference_session(self):
        """actor_reads_target: teacher-forced and own-action segments == ReferenceSession (the
        actor's extra input is the object rows pooled by the object scorer's softmax), and the
        action logits differ from the actor's alone."""
        import copy
        c = copy.deepcopy(self.c)
        c.actor_reads_target = True
        m = EmBERT(c)
        random_init(m, 3)
        m.eval()
        ex_i, ex = self.longest_example()
        with torch.no_grad():
            forced, own, alone = [], [], []
            mem = own_mem = train.zero_memory(m, 1)
            last = None
            for seg in self.ds.batch_tensors(c, [ex_i]):
                o, _, mem = train.segment_forward(m, seg, mem, self.tok.cls)
                forced.append(o["action_logits"])
                alone.append(m.actor(o["decoded"]))
                o, own_mem, last = train.segment_forward_own_actions(m, seg, own_mem, self.tok.cls, last)
                own.append(o["action_logits"])
            forced, own, alone = torch.cat(forced), torch.cat(own), torch.cat(alone)
            for gold, got in ((True, forced), (False, own)):
                ref = torch.stack([o["action_logits"] for o in self.reference_steps(m, ex, gold_previous_action=gold)])
                self.assertLess((got - ref).abs().max().item(), 1e-5, f"gold previous action: {gold}")
        self.assertGreater((forced - alone).abs().max().item(), 1e-2)

    def test_target_row_pools_the_chosen_detections(self):
        """model.target_row: softmax over the real detections only, zeros for a step with none, and
        no gradient into the object logits."""
        from embert.model import target_row
        logits = torch.tensor([[2.0, 0.0, float("-inf")], [float("-inf")] * 3], requires_grad=True)
        rows = torch.arange(2 * 3 * 2, dtype=torch.float32).view(2, 3, 2).requires_grad_()
        mask = torch.tensor([[1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
        t = target_row(logits, rows, mask)
        p = torch.softmax(torch.tensor([2.0, 0.0]), 0)
        self.assertTrue(torch.allclose(t[0], p[0] * rows[0, 0] + p[1] * rows[0, 1]))
        self.assertTrue(torch.equal(t[1], torch.zeros(2)))
        t.sum().backward()
        self.assertIsNone(logits.grad)
        self.assertTrue(torch.allclose(rows.grad[0, :2, 0], p))

    def test_blind_accuracy_is_the_accuracy_without_detections(self):
        """evaluate's action_acc_blind = the teacher-forced accuracy of the same batches with every
        detection removed (features and mask zero), memory carried the same way."""
        m = self.model()
        r = train.evaluate(m, self.ds, 3, self.tok.cls)
        ok = own_ok = n = 0
        with torch.no_grad():
            for idx in self.ds.batches(3, 0, 0):
                mem = own_mem = train.zero_memory(m, len(idx))
                last = None
                for seg in self.ds.batch_tensors(self.c, idx):
                    seg = dict(seg, feats=torch.zeros_like(seg["feats"]), mask=torch.zeros_like(seg["mask"]))
                    o, _, mem = train.segment_forward(m, seg, mem, self.tok.cls)
                    own, own_mem, last = train.segment_forward_own_actions(m, seg, own_mem, self.tok.cls, last)
                    a = seg["action"][seg["valid"]]
                    ok += int((o["action_logits"].argmax(-1) == a).sum())
                    own_ok += int((own["action_logits"].argmax(-1) == a).sum())
                    n += a.numel()
        self.assertEqual(r["steps"], n)
        self.assertAlmostEqual(r["action_acc_blind"], ok / n)
        self.assertAlmostEqual(r["action_acc_own_blind"], own_ok / n)

    def test_own_action_recall_and_share(self):
        """evaluate's action_recall_own / action_share_own: per action, the share of its gold
        steps the own-action policy gets right, and the share of all steps it chooses it."""
        m = self.model()
        r = train.evaluate(m, self.ds, 3, self.tok.cls)
        gold, chosen, right = {}, {}, {}
        with torch.no_grad():
            for idx in self.ds.batches(3, 0, 0):
                mem, last = train.zero_memory(m, len(idx)), None
                for seg in self.ds.batch_tensors(self.c, idx):
                    own, mem, last = train.segment_forward_own_actions(m, seg, mem, self.tok.cls, last)
                    a = seg["action"][seg["valid"]]
                    for g, x in zip(a.tolist(), own["action_logits"].argmax(-1).tolist()):
                        gold[g] = gold.get(g, 0) + 1
                        chosen[x] = chosen.get(x, 0) + 1
                        right[g] = right.get(g, 0) + int(g == x)
        n = sum(gold.values())
        names = self.c.actions
        self.assertEqual(r["action_recall_own"], {names[g]: round(right[g] / k, 4) for g, k in gold.items()})
        self.assertEqual(r["action_share_own"], {names[x]: round(k / n, 4) for x, k in chosen.items()})
        self.assertAlmostEqual(r["action_acc_own"], sum(right.values()) / n)

    def test_own_actions_equal_reference_session(self):
        """segment_forward_own_actions == ReferenceSession stepping with its own previous action
        (as embertd), on the gold states and instructions, across segment boundaries; and the
        teacher-forced pass differs from it (the previous action is an input)."""
        m = self.model()
        m.eval()
        ds, c = self.ds, self.c
        ex_i, ex = self.longest_example()
        with torch.no_grad():
            outs, forced = [], []
            mem, last = train.zero_memory(m, 1), None
            for seg in ds.batch_tensors(c, [ex_i]):
                forced.append(train.segment_forward(m, seg, mem, self.tok.cls)[0]["action_logits"])
                o, mem, last = train.segment_forward_own_actions(m, seg, mem, self.tok.cls, last)
                outs.append(o["action_logits"])
            got, forced = torch.cat(outs), torch.cat(forced)
            for i, ref in enumerate(self.reference_steps(m, ex, gold_previous_action=False)):
                self.assertLess((got[i] - ref["action_logits"]).abs().max().item(), 1e-5, f"step {i}")
            self.assertGreater((got - forced).abs().max().item(), 1e-4)

    def test_previous_action_dropout(self):
        seg = self.ds.batch_tensors(self.c, list(range(len(self.ds.examples))))[0]
        start = self.c.num_actions
        self.assertIs(train.drop_previous_actions(seg, 0.0, start), seg)
        torch.manual_seed(5)
        half = train.drop_previous_actions(seg, 0.5, start)["prev_action"]
        torch.manual_seed(5)
        self.assertTrue(torch.equal(half, train.drop_previous_actions(seg, 0.5, start)["prev_action"]))
        kept = half == seg["prev_action"]
        self.assertTrue(bool((half[~kept] == start).all()))
        changed = int((~kept).sum())
        self.assertGreater(changed, 0)
        self.assertLess(changed, seg["prev_action"].numel())
        self.assertTrue(bool((train.drop_previous_actions(seg, 1.0, start)["prev_action"] == start).all()))
        dropped = train.drop_previous_actions(seg, 0.5, start)
        self.assertTrue(all(dropped[k] is seg[k] for k in seg if k != "prev_action"))   # the rest untouched

    def test_no_gradient_crosses_a_segment_boundary(self):
        m = self.model()
        ds, c = self.ds, self.c
        idx = [max(range(len(ds.examples)), key=lambda i: ds.examples[i]["len"])]
        seg1, seg2 = ds.batch_tensors(c, idx)[:2]
        seg1 = dict(seg1)
        seg1["feats"] = seg1["feats"].clone().requires_grad_(True)
        out1, st1, mem = train.segment_forward(m, seg1, train.zero_memory(m, 1), self.tok.cls)
        out2, st2, _ = train.segment_forward(m, seg2, mem, self.tok.cls)
        loss2 = sum(train.segment_losses(m, seg2, out2, st2).values())
        g, = torch.autograd.grad(loss2, seg1["feats"], allow_unused=True)
        self.assertTrue(g is None or float(g.abs().max()) == 0.0)
        # ... while the memory does carry segment 1 into segment 2's outputs
        _, _, fresh = train.segment_forward(m, seg1, train.zero_memory(m, 1), self.tok.cls)
        self.assertGreater(float(fresh.abs().max()), 0.0)
        out2b, _, _ = train.segment_forward(m, seg2, train.zero_memory(m, 1), self.tok.cls)
        self.assertGreater(float((out2b["action_logits"] - out2["action_logits"]).abs().max()), 1e-6)
        # and the loss of segment 1 does reach segment 1's inputs
        loss1 = sum(train.segment_losses(m, seg1, out1, st1).values())
        g1, = torch.autograd.grad(loss1, seg1["feats"])
        self.assertGreater(float(g1.abs().max()), 0.0)


    def test_bucketed_visual_pass_equals_the_padded_one(self):
        """visual_bucketed (steps grouped by detection count, each group only as wide as it
        needs) gives visual_batch's result on every real row."""
        m = self.model()
        ds, c = self.ds, self.c
        seg = ds.batch_tensors(c, list(range(len(ds.examples))))[0]
        vrows = seg["valid"].nonzero().squeeze(1)
        self.assertGreater(len(vrows), 8)
        widths = seg["mask"].sum(1)
        self.assertGreater(int(widths.max() - widths.min()), 0)     # groups of different widths
        with torch.no_grad():
            kv, tm, _ = train.language_batch(m, seg["ids"], seg["types"], seg["lengths"])
            lang = seg["lang"][vrows]
            a = train.visual_bucketed(m, self.tok.cls, seg["feats"], seg["mask"], kv, tm, lang, rows=3)
            b = train.visual_batch(m, self.tok.cls, seg["feats"], seg["mask"], kv, tm, lang)
        real = torch.cat([torch.ones(len(vrows), 1), seg["mask"]], 1) > 0
        self.assertEqual(a.shape, b.shape)
        self.assertLess(float((a - b).abs()[real].max()), 1e-5)

    def test_agent_heading_in_the_batches(self):
        """object_heading "agent": the batches' heading features are the world ones of a step
        taken facing yaw 0 (features.py with agent yaw 0), and differ from "world" where the
        agent faces elsewhere."""
        ds = self.ds
        c = train.sized("tiny", self.c.vocab_size, ds.feature_dim, len(ds.classes))
        c.objects_per_view = list(self.c.objects_per_view)
        yaw = ds.steps["step_agent_yaw_deg"]
        t = int((yaw % 360 != 0).nonzero()[0])
        world, _, _ = ds.object_inputs(c, [t])
        c.object_heading = "agent"
        agent, mask, _ = ds.object_inputs(c, [t])
        c.object_heading = "world"
        self.assertGreater(float((world - agent).abs().max()), 1e-3)
        lo, views = int(ds.step_det_lo[t]), []
        for v, n in enumerate(ds.steps["step_view_counts"][t].tolist()):
            views.append([(ds.dets["det_box"][lo + j].float() + torch.tensor([0.0, 0.0, 1.0, 1.0]),
                           ds.dets["det_features"][lo + j].float()) for j in range(min(n, c.objects_per_view[v]))])
            lo += n
        ref, _ = object_features(c, views, 0.0, float(ds.steps["step_horizon_deg"][t]))
        self.assertLess(float((agent[0] - ref).abs().max()), 1e-6)


class TrainingTest(Fixture):
    def test_loss_falls_and_seed_determines_losses(self):
        with tempfile.TemporaryDirectory() as d:
            h = train.run(args(self.data, os.path.join(d, "a"), epochs=8, valid=self.data), log=lambda s: None)
            h2 = train.run(args(self.data, os.path.join(d, "b"), epochs=8, stop_after=1), log=lambda s: None)
            h3 = train.run(args(self.data, os.path.join(d, "c"), epochs=8, stop_after=1, seed=2), log=lambda s: None)
        first, last = h[0]["loss"], h[-1]["loss"]
        # the released initialisation (std 0.02) starts slowly on this tiny set: 9.5 -> 8.3
        self.assertLess(last["loss"], 0.9 * first["loss"])
        self.assertLess(last["action"], first["action"])
        for k, v in h[0]["loss"].items():   # same seed, same first epoch
            self.assertAlmostEqual(v, h2[0]["loss"][k], delta=1e-4, msg=k)
        self.assertNotAlmostEqual(h3[0]["loss"]["loss"], h2[0]["loss"]["loss"], delta=1e-4)
        self.assertEqual(set(first), {"loss", "action", "object", "instr", "nav", "recp", "vrc"})
        self.assertLessEqual(0.0, h[-1]["valid"]["action_acc_blind"])

    def test_resume_equals_uninterrupted_run(self):
        with tempfile.TemporaryDirectory() as d:
            # with previous-action dropout, so that its random draws must resume exactly too
            kw = dict(epochs=3, valid=self.data, prev_action_dropout=0.5)
            full = train.run(args(self.data, os.path.join(d, "full"), **kw), log=lambda s: None)
            part = os.path.join(d, "part")
            h1 = train.run(args(self.data, part, stop_after=1, **kw), log=lambda s: None)
            self.assertEqual(len(h1), 1)
            res = train.run(args(self.data, part, resume=True, **kw), log=lambda s: None)
            a, b = load_folder(os.path.join(d, "full", "model-last")), load_folder(os.path.join(part, "model-last"))
            with self.assertRaises(SystemExit) as e:
                train.run(args(self.data, os.path.join(d, "none"), epochs=3, resume=True), log=lambda s: None)
            self.assertIn("checkpoint.pt", str(e.exception))
        self.assertEqual(len(res), 3)
        for k, v in a.state_dict().items():
            self.assertTrue(torch.equal(v, b.state_dict()[k]), k)
        self.assertEqual(full[-1]["loss"], res[-1]["loss"])
        self.assertEqual(full[-1]["valid"], res[-1]["valid"])
        self.assertIn("action_acc_own", full[-1]["valid"])
        self.assertIn("action_acc_bigram", full[-1]["valid"])

    def test_exported_threshold_is_the_validation_best(self):
        with tempfile.TemporaryDirectory() as d:
            h = train.run(args(self.data, os.path.join(d, "cal"), epochs=2, valid=self.data), log=lambda s: None)
            h0 = train.run(args(self.data, os.path.join(d, "fixed"), epochs=2, valid=self.data,
                                calibrate_threshold=False), log=lambda s: None)
            cal = json.load(open(os.path.join(d, "cal", "model-last", "config.json")))
            fixed = json.load(open(os.path.join(d, "fixed", "model-last", "config.json")))
        v = h[-1]["valid"]
        self.assertAlmostEqual(cal["next_instruction_threshold"], v["instr_threshold"], places=6)
        self.assertGreaterEqual(v["instr_f1"], v["instr_f1_at_0.75"])
        self.assertEqual(fixed["next_instruction_threshold"], 0.75)
        self.assertEqual(h0[-1]["loss"], h[-1]["loss"])          # calibration does not touch training
        self.assertEqual(cal["object_heading"], "agent")         # the trainer's default frame

    def test_best_threshold(self):
        prob = torch.tensor([0.1, 0.2, 0.37, 0.5, 0.9, 0.32])   # 0.35 is the lowest perfect cut
        label = torch.tensor([0.0, 0.0, 1.0, 1.0, 1.0, 0.0])
        self.assertEqual(train.best_threshold(prob, label), (0.35, 1.0))
        self.assertAlmostEqual(train.threshold_f1(prob, label, 0.75), 0.5)

    def test_device_choice(self):
        self.assertEqual(train.resolve_device("cpu").type, "cpu")
        self.assertEqual(train.resolve_device("auto").type, "cuda" if torch.cuda.is_available() else "cpu")
        if not torch.cuda.is_available():
            with self.assertRaises(SystemExit) as e:
                train.resolve_device("cuda")
            self.assertIn("--device cuda", str(e.exception))

    def test_dropout_changes_training_and_bad_values_are_refused(self):
        with tempfile.TemporaryDirectory() as d:
            a = train.run(args(self.data, os.path.join(d, "a"), epochs=1), log=lambda s: None)
            b = train.run(args(self.data, os.path.join(d, "b"), epochs=1, prev_action_dropout=0.5),
                          log=lambda s: None)
            with self.assertRaises(SystemExit) as e:
                train.run(args(self.data, os.path.join(d, "c"), epochs=1, prev_action_dropout=1.5),
                          log=lambda s: None)
        self.assertNotEqual(a[0]["loss"]["action"], b[0]["loss"]["action"])
        self.assertIn("--prev-action-dropout = 1.5", str(e.exception))

    def test_bigram_baseline(self):
        ds, n = self.ds, self.c.num_actions
        pol = train.previous_action_bigram(ds, n)
        self.assertEqual(pol.shape, (n + 1,))
        # brute force: the most frequent successor of each previous action
        from collections import Counter
        succ = {}
        for e in ds.examples:
            a = ds.steps["step_action"][e["lo"]:e["lo"] + e["len"]].tolist()
            for p_, x in zip([n] + a[:-1], a):
                succ.setdefault(p_, Counter())[x] += 1
        ok = sum(cnt[int(pol[p_])] for p_, cnt in succ.items())
        self.assertEqual(ok, sum(max(cnt.values()) for cnt in succ.values()))
        total = sum(e["len"] for e in ds.examples)
        self.assertAlmostEqual(train.bigram_accuracy(ds, pol, n), ok / total)

    def test_init_starts_from_a_model_folder(self):
        """--init: the folder's config, vocabulary and weights; with a vanishing learning rate the
        fine-tuned model is the folder's model."""
        with tempfile.TemporaryDirectory() as d:
            train.run(args(self.data, os.path.join(d, "a"), epochs=1), log=lambda s: None)
            src = os.path.join(d, "a", "model-best")
            train.run(args(self.data, os.path.join(d, "b"), epochs=1, init=src, lr=1e-12, size="small"),
                      log=lambda s: None)
            a, b = load_folder(src), load_folder(os.path.join(d, "b", "model-last"))
            fresh = train.run(args(self.data, os.path.join(d, "c"), epochs=1, lr=1e-12), log=lambda s: None)
            c = load_folder(os.path.join(d, "c", "model-last"))
            with open(os.path.join(src, "vocab.txt")) as f, open(os.path.join(d, "b", "model-last", "vocab.txt")) as g:
                self.assertEqual(f.read(), g.read())
        self.assertEqual(a.c.to_json(), b.c.to_json())      # not --size small
        sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
        self.assertLess(max((sa[k] - sb[k]).abs().max().item() for k in sa), 1e-6)
        self.assertGreater(max((sa[k] - sc[k]).abs().max().item() for k in sa), 1e-2)
        self.assertTrue(fresh)

    def base_init_and_new(self, new_epochs=1, **option):
        """A base model trained for an epoch, that model fine-tuned with the trainer `option` at
        a vanishing learning rate, and a new model trained with it: the three exported models."""
        with tempfile.TemporaryDirectory() as d:
            train.run(args(self.data, os.path.join(d, "a"), epochs=1), log=lambda s: None)
            src = os.path.join(d, "a", "model-best")
            train.run(args(self.data, os.path.join(d, "b"), epochs=1, init=src, lr=1e-12, **option),
                      log=lambda s: None)
            train.run(args(self.data, os.path.join(d, "c"), epochs=new_epochs, **option), log=lambda s: None)
            return tuple(load_folder(os.path.join(d, *p)) for p in (("a", "model-best"), ("b", "model-last"),
                                                                    ("c", "model-last")))

    def test_actor_reads_target_for_a_new_model_and_with_init(self):
        """--actor-reads-target: a new model's config has it and its export loads; with --init it
        adds a fresh target_actor to the folder's model and keeps every other weight."""
        a, b, c = self.base_init_and_new(actor_reads_target=True)
        self.assertFalse(a.c.actor_reads_target)
        self.assertTrue(b.c.actor_reads_target and c.c.actor_reads_target)
        sa, sb = a.state_dict(), b.state_dict()
        self.assertEqual(sorted(k for k in sb if k not in sa),
                         sorted(f"target_actor._linear_layers.{i}.{p}" for i in (0, 1) for p in ("weight", "bias")))
        self.assertLess(max((sa[k] - sb[k]).abs().max().item() for k in sa), 1e-6)
        self.assertGreater(sb["target_actor._linear_layers.1.weight"].abs().max().item(), 0.0)

    def test_object_tags_classifier_is_the_nearest_centroid(self):
        """tags.fit_classifier: one linear layer whose argmax is the nearest standardised centroid,
        calibrated so the held-out confidence is near the held-out accuracy; a class without rows
        is never chosen."""
        g = torch.Generator().manual_seed(0)
        k, d, n = 5, 12, 4000
        centres = torch.randn(k, d, generator=g) * 3.0
        cls = torch.randint(0, k - 1, (n,), generator=g)           # class k-1 has no rows
        feats = centres[cls] + torch.randn(n, d, generator=g) * torch.linspace(0.5, 2.0, d)
        w, b, t, acc = tags.fit_classifier(feats, cls, k)
        half = n // 2
        fit = feats[:half]
        mean, std = fit.mean(0), fit.std(0).clamp_min(1e-3)
        z = (feats[half:] - mean) / std
        mu = torch.stack([((fit[cls[:half] == j] - mean) / std).mean(0) for j in range(k - 1)])
        nearest = torch.cdist(z, mu).argmin(1)
        logits = feats[half:] @ w.T + b
        self.assertTrue(torch.equal(logits.argmax(1), nearest))
        self.assertAlmostEqual(acc, float((nearest == cls[half:]).float().mean()), places=6)
        self.assertGreater(acc, 0.8)
        confidence = float(torch.softmax(logits, 1).max(1).values.mean())
        self.assertLess(abs(confidence - acc), 0.1)
        self.assertTrue(bool((torch.softmax(logits, 1)[:, k - 1] < 1e-6).all()))
        self.assertGreater(t, 0)
        self.assertEqual([tags.class_words(x) for x in ("TissueBox", "CD", "AppleSliced", "Mug", "")],
                         ["tissue box", "cd", "apple sliced", "mug", ""])

    def test_object_tags_for_a_new_model_and_with_init(self):
        """--object-tags: a new model gets object_tags = the data's classes and the fitted
        classifier, which training leaves as it is; with --init it adds the tag layers to the
        folder's model and keeps every other weight; the tags change the outputs."""
        a, b, c = self.base_init_and_new(new_epochs=2, object_tags=True)
        self.assertEqual(a.c.object_tags, 0)
        self.assertEqual(b.c.object_tags, len(self.ds.classes))
        self.assertEqual(c.c.object_tags, len(self.ds.classes))
        sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
        self.assertEqual(sorted(k for k in sb if k not in sa),
                         ["embert.bert.tag_classifier.bias", "embert.bert.tag_classifier.weight",
                          "embert.bert.tag_embedding.weight"])
        self.assertLess(max((sa[k] - sb[k]).abs().max().item() for k in sa), 1e-6)
        # every detection row of the small data set is used, so the fit is the same in both runs
        feats, cls = tags.sample_rows(self.ds, 400_000, 0)
        w, bias, _, _ = tags.fit_classifier(feats, cls, len(self.ds.classes))
        for m in (sb, sc):
            self.assertTrue(torch.allclose(m["embert.bert.tag_classifier.weight"][:, :self.ds.feature_dim], w))
            self.assertTrue(torch.allclose(m["embert.bert.tag_classifier.bias"], bias))
            self.assertEqual(float(m["embert.bert.tag_classifier.weight"][:, self.ds.feature_dim:].abs().max()), 0.0)
        self.assertGreater(float(sb["embert.bert.tag_embedding.weight"].abs().max()), 0.0)
        feats_in, _, _ = self.ds.object_inputs(a.c, [0])
        with torch.no_grad():
            self.assertFalse(torch.allclose(a.embed_objects(feats_in), b.embed_objects(feats_in)))
        # both name the classes, and each interaction's targets, for embertd's object grounding
        st = self.ds.steps
        for m in (b, c):
            self.assertEqual(m.c.object_tag_classes, self.ds.classes)
            self.assertEqual(m.c.object_tag_targets, tags.target_classes(self.ds))
        self.assertTrue(b.c.object_tag_targets)
        self.assertFalse(set(b.c.object_tag_targets) & set(tags.NAVIGATION))
        for action, names in b.c.object_tag_targets.items():
            a_idx = self.ds.actions.index(action)
            at = (st["step_action"].long() == a_idx) & (st["step_object"].long() >= 0)
            rows = self.ds.step_det_lo[at] + st["step_object"].long()[at]
            want = {self.ds.classes[k] for k in self.ds.dets["det_class"].long()[rows].tolist()}
            self.assertEqual(set(names), want - {""}, action)

    def test_released_initialisation(self):
        """init_weights: normal(0, 0.02) weights, zero biases, unit LayerNorms, and a
        previous-action embedding that no longer drowns the attention over the states."""
        torch.manual_seed(0)
        c = train.sized("small", 300, 16, 10)
        m = EmBERT(c)
        init_weights(m)
        for name, p in m.named_parameters():
            if p.dim() == 2 and p.numel() >= 4096:
                self.assertAlmostEqual(p.std().item(), 0.02, delta=0.002, msg=name)
            elif name.endswith("LayerNorm.weight") or name.endswith("layer_norm.weight"):
                self.assertTrue(torch.equal(p, torch.ones_like(p)), name)
            elif name.endswith(".bias"):
                self.assertTrue(torch.equal(p, torch.zeros_like(p)), name)
            elif name.endswith("r_w_bias") or name.endswith("r_r_bias"):
                self.assertLess(p.abs().max().item(), 0.2, name)
                self.assertGreater(p.abs().max().item(), 0.0, name)
        emb = m.state_encoder.word_emb(torch.arange(c.num_actions + 2)).std().item()
        attn = m.state_encoder.layers[0].dec_attn
        v = attn.kv_net(torch.randn(256, c.hidden_size)).chunk(2, -1)[1]
        self.assertLess(emb, attn.o_net(v).std().item())
        torch.manual_seed(0)
        default = EmBERT(c).state_encoder.word_emb(torch.arange(c.num_actions + 2)).std().item()
        self.assertGreater(default, 100 * emb)      # torch's N(0, 1) table: std ~6.5 at this size

    def test_init_std_chooses_the_initialisation(self):
        with tempfile.TemporaryDirectory() as d:
            a = train.run(args(self.data, os.path.join(d, "a"), epochs=1), log=lambda s: None)
            b = train.run(args(self.data, os.path.join(d, "b"), epochs=1, init_std=0.0), log=lambda s: None)
            with self.assertRaises(SystemExit) as e:
                train.run(args(self.data, os.path.join(d, "c"), epochs=1, init_std=-1.0), log=lambda s: None)
        self.assertNotEqual(a[0]["loss"]["action"], b[0]["loss"]["action"])
        self.assertIn("--init-std = -1.0 is not in [0, 1]", str(e.exception))

    def test_mem_len_sets_the_new_models_decoder_memory(self):
        with tempfile.TemporaryDirectory() as d:
            train.run(args(self.data, os.path.join(d, "a"), epochs=1, mem_len=2), log=lambda s: None)
            exported = load_folder(os.path.join(d, "a", "model-last"))
            with self.assertRaises(SystemExit) as bad:
                train.run(args(self.data, os.path.join(d, "b"), epochs=1, mem_len=5000), log=lambda s: None)
            with self.assertRaises(SystemExit) as other:
                train.run(args(self.data, os.path.join(d, "a"), epochs=2, mem_len=3, resume=True),
                          log=lambda s: None)
        self.assertEqual(exported.c.decoder_mem_len, 2)
        self.assertNotEqual(self.c.decoder_mem_len, 2)
        self.assertIn("--mem-len = 5000 is not in [1, 4096]", str(bad.exception))
        self.assertIn("the checkpoint has mem_len 2, not --mem-len 3", str(other.exception))

    def test_freeze_encoder_trains_only_the_decoder_and_heads(self):
        with tempfile.TemporaryDirectory() as d:
            train.run(args(self.data, os.path.join(d, "a"), epochs=1), log=lambda s: None)
            src = os.path.join(d, "a", "model-last")
            train.run(args(self.data, os.path.join(d, "b"), epochs=1, init=src, freeze_encoder=True),
                      log=lambda s: None)
            with self.assertRaises(SystemExit) as e:
                train.run(args(self.data, os.path.join(d, "c"), epochs=1, freeze_encoder=True), log=lambda s: None)
            with self.assertRaises(SystemExit) as unfrozen:
                train.run(args(self.data, os.path.join(d, "b"), epochs=2, resume=True), log=lambda s: None)
            a, b = load_folder(src).state_dict(), load_folder(os.path.join(d, "b", "model-last")).state_dict()
        moved = {k for k in a if not torch.equal(a[k], b[k])}
        self.assertTrue(moved)
        self.assertFalse({k for k in moved if k.startswith("embert.")})
        self.assertTrue({k for k in moved if k.startswith("state_encoder.")})
        self.assertTrue({k for k in moved if k.startswith("actor.")})
        self.assertIn("--freeze-encoder needs --init", str(e.exception))
        self.assertIn("trained with --freeze-encoder; resume it the same way", str(unfrozen.exception))

    def test_action_balance_weighs_the_action_loss(self):
        ds, n = self.ds, self.c.num_actions
        counts = torch.zeros(n)
        for e in ds.examples:
            counts += torch.bincount(ds.steps["step_action"][e["lo"]:e["lo"] + e["len"]].long(),
                                     minlength=n).float()
        seen = counts > 0
        self.assertGreater(int(seen.sum()), 2)
        self.assertTrue(torch.equal(train.action_class_weights(ds, n, 0.0), seen.float()))
        w = train.action_class_weights(ds, n, 1.0)
        totals = (w * counts)[seen]    # power 1: every action the same total weight
        self.assertLess(float((totals - totals[0]).abs().max()), 1e-4 * float(totals[0]))
        self.assertTrue(bool((w[~seen] == 0).all()))
        half = train.action_class_weights(ds, n, 0.5)
        self.assertTrue(torch.allclose(half[seen], w[seen].sqrt()))
        # the weighted L_A is the weighted mean of the steps' cross-entropies
        m = self.model()
        seg = ds.batch_tensors(self.c, [0, 1])[0]
        out, st, _ = train.segment_forward(m, seg, train.zero_memory(m, 2), self.tok.cls)
        got = train.segment_losses(m, seg, out, st, action_weight=w)["action"]
        a = seg["action"][seg["valid"]]
        ce = torch.nn.functional.cross_entropy(out["action_logits"], a, reduction="none")
        self.assertAlmostEqual(float(got), float((w[a] * ce).sum() / w[a].sum()), places=5)
        plain = train.segment_losses(m, seg, out, st)["action"]
        self.assertAlmostEqual(float(plain), float(ce.mean()), places=5)
        # and a run with it trains differently from one without
        with tempfile.TemporaryDirectory() as d:
            logged = []
            a0 = train.run(args(self.data, os.path.join(d, "a"), epochs=1), log=lambda s: None)
            a1 = train.run(args(self.data, os.path.join(d, "b"), epochs=1, action_balance=1.0),
                           log=logged.append)
        self.assertNotEqual(a0[0]["loss"]["action"], a1[0]["loss"]["action"])
        self.assertTrue(any(s.startswith("action weights: ") for s in logged))
        for bad, text in (({"action_balance": -1.0}, "--action-balance = -1.0 is not in [0, 2]"),
                          ({"nav_direction_loss": -0.5}, "--nav-direction-loss = -0.5 is not in [0, 100]")):
            with tempfile.TemporaryDirectory() as d, self.assertRaises(SystemExit) as e:
                train.run(args(self.data, d, epochs=1, **bad), log=lambda s: None)
            self.assertIn(text, str(e.exception))

    def test_nav_directions_from_the_targets_heading(self):
        import math
        c = train.sized("tiny", 50, 4, 3)
        dv = c.visual_feature_dim
        angles = [0.0, 60.0, 180.0, -90.0, -44.0, 135.0]     # degrees, clockwise from the facing
        n, K = len(angles) + 2, 3
        feats = torch.zeros(n, K, c.object_feature_dim)
        slots = torch.full((n, K), -1, dtype=torch.long)
        nav = torch.full((n,), -100, dtype=torch.long)
        for i, a in enumerate(angles):
            # the target sits in column 1 of its step, with a decoy in column 0
            slots[i, 0], slots[i, 1] = 7, 20 + i
            feats[i, 1, dv], feats[i, 1, dv + 1] = math.sin(math.radians(a)), math.cos(math.radians(a))
            feats[i, 0, dv + 1] = -1.0
            nav[i] = 20 + i
        slots[n - 2, 0] = 5
        nav[n - 2] = 6          # a target that is not among the step's kept detections
        seg = {"valid": torch.ones(n, dtype=torch.bool), "nav": nav, "slots": slots, "feats": feats}
        got = train.nav_directions(seg, c).tolist()
        self.assertEqual(got, [0, 1, 2, 3, 0, 2, -100, -100])
        self.assertEqual(train.NAV_DIRECTIONS[got[3]], "left")

    def test_nav_direction_loss_trains_a_head_that_is_not_exported(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "run")
            h = train.run(args(self.data, out, epochs=1, nav_direction_loss=0.5), log=lambda s: None)
            self.assertIn("navdir", h[0]["loss"])
            self.assertGreater(h[0]["loss"]["navdir"], 0.0)
            ckpt = torch.load(os.path.join(out, "checkpoint.pt"), map_location="cpu")
            self.assertEqual(set(ckpt["nav_direction_head"]), {"linear.weight", "linear.bias"})
            load_folder(os.path.join(out, "model-last"))     # strict: the head is not in the folder
            with self.assertRaises(SystemExit) as e:
                train.run(args(self.data, out, epochs=2, resume=True), log=lambda s: None)
            self.assertIn("trained with --nav-direction-loss; resume it the same way", str(e.exception))
            h2 = train.run(args(self.data, out, epochs=2, resume=True, nav_direction_loss=0.5), log=lambda s: None)
            self.assertEqual(len(h2), 2)
            # from the state h_t instead of the decoder output: a different term, the same model
            hs = train.run(args(self.data, os.path.join(d, "state"), epochs=1, nav_direction_loss=0.5,
                                nav_direction_from="state"), log=lambda s: None)
            self.assertNotEqual(hs[0]["loss"]["navdir"], h[0]["loss"]["navdir"])
            # and from the CLS row before the product with [SEP]: a third term
            hc = train.run(args(self.data, os.path.join(d, "cls"), epochs=1, nav_direction_loss=0.5,
                                nav_direction_from="cls"), log=lambda s: None)
            self.assertNotIn(hc[0]["loss"]["navdir"], (h[0]["loss"]["navdir"], hs[0]["loss"]["navdir"]))
            with self.assertRaises(SystemExit) as e:
                train.run(args(self.data, os.path.join(d, "world"), epochs=1, nav_direction_loss=0.5,
                               object_heading="world"), log=lambda s: None)
            self.assertIn("--nav-direction-loss needs object_heading", str(e.exception))

    def test_target_attention_matches_the_probe(self):
        """The trainer's last-layer CLS attention on the navigation target (bucketed visual pass)
        equals what probe.cls_attention computes layer by layer without buckets."""
        from embert import probe
        m = self.model()
        m.eval()
        masses = []
        with torch.no_grad():
            for idx in self.ds.batches(16, 0, 0):
                mem = train.zero_memory(m, len(idx))
                for seg in self.ds.batch_tensors(self.c, idx):
                    out, _, mem = train.segment_forward(m, seg, mem, self.tok.cls, target_attention=True)
                    has = train.nav_target_columns(seg) >= 0
                    self.assertTrue(bool((out["cls_target_attention"][~has] == 0).all()))
                    masses.append(out["cls_target_attention"][has])
        mass = torch.cat(masses)
        got = probe.cls_attention(m, self.ds, self.tok.cls)
        self.assertEqual(got["steps"], len(mass))
        self.assertGreater(len(mass), 0)
        self.assertAlmostEqual(float(mass.mean()), got["target"][-1], places=5)

    def test_cls_target_attention_loss_pulls_the_cls_row_to_the_target(self):
        from embert import probe
        with tempfile.TemporaryDirectory() as d:
            share = {}
            for w in (0.0, 5.0):
                out = os.path.join(d, str(w))
                h = train.run(args(self.data, out, epochs=4, cls_target_attention=w), log=lambda s: None)
                self.assertEqual("clsatt" in h[0]["loss"], w > 0)
                folder = os.path.join(out, "model-last")
                m = load_folder(folder)
                m.eval()
                tok = Tokenizer(os.path.join(folder, "vocab.txt"), m.c.max_text_length)
                share[w] = probe.cls_attention(m, Dataset(self.data, tok), tok.cls)["target"][-1]
            self.assertGreater(share[5.0], 2 * share[0.0])
            with self.assertRaises(SystemExit) as e:
                train.run(args(self.data, os.path.join(d, "bad"), cls_target_attention=-1.0), log=lambda s: None)
            self.assertIn("--cls-target-attention = -1.0 is not in [0, 100]", str(e.exception))

    def test_no_nav_drops_the_term(self):
        with tempfile.TemporaryDirectory() as d:
            h = train.run(args(self.data, d, epochs=1, no_nav=True), log=lambda s: None)
        self.assertNotIn("nav", h[0]["loss"])


class ProbeTest(Fixture):
    def test_probes_of_the_state(self):
        from embert import probe
        m = self.model()
        out = probe.probe(m, self.tok, self.ds, self.ds, hidden=16, iters=300)
        n = self.c.num_actions
        steps = sum(e["len"] for e in self.ds.examples)
        self.assertEqual((out["train_steps"], out["valid_steps"]), (steps, steps))
        self.assertAlmostEqual(out["model_valid_acc"], train.evaluate(m, self.ds, 3, self.tok.cls, False)["action_acc"])
        # a softmax over the one-hot previous action fits the bigram policy on its own data
        bigram = train.bigram_accuracy(self.ds, train.previous_action_bigram(self.ds, n), n)
        self.assertAlmostEqual(out["prev"]["train"], bigram, delta=1.0 / steps + 1e-9)
        # the state (from a random model, not a constant) lets the MLP fit the training steps better
        self.assertGreater(out["prev+state mlp16"]["train"], out["prev"]["train"])
        self.assertEqual(set(out), {"train_steps", "valid_steps", "model_valid_acc", "prev", "prev+state",
                                    "prev+blind", "prev+decoder", "prev mlp16", "prev+state mlp16", "prev+blind mlp16",
                                    "prev+decoder mlp16"})


    def test_cls_attention_shares(self):
        from embert import probe
        m = self.model()
        out = probe.cls_attention(m, self.ds, self.tok.cls)
        layers = self.c.num_hidden_layers
        self.assertGreater(out["steps"], 0)
        self.assertLessEqual(out["steps"], sum(e["len"] for e in self.ds.examples))
        for li in range(layers):
            # every key is [CLS], text or an object, and the target is one of the objects
            self.assertAlmostEqual(out["cls"][li] + out["text"][li] + out["objects"][li], 1.0, places=5)
            self.assertGreater(out["target"][li], 0.0)
            self.assertLess(out["target"][li], out["objects"][li])
        self.assertGreater(out["target_if_even"], 0.0)
        self.assertLessEqual(out["target_if_even"], 1.0)
        # the direction probes, per layer input and output: the CLS row enters every step the same,
        # so from it the probe can only guess the most frequent direction; the target's own
        # embedding carries its heading features
        self.assertEqual(len(out["direction_from_target_row"]), layers + 1)
        self.assertEqual(len(out["direction_from_cls_row"]), layers + 1)
        self.assertAlmostEqual(out["direction_from_cls_row"][0], out["direction_majority"])
        self.assertGreater(out["direction_from_target_row"][0], out["direction_majority"] + 0.2)


class ExportTest(Fixture):
    def test_export_loads_in_cpp_with_the_same_outputs(self):
        """The trained model folder and one synthetic episode through the existing C++ parity
        harness (tests/model/parity_test.cc, ParityTest.*): reference outputs from ReferenceSession."""
        binary = os.path.join(os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build")), "bin",
                              "embert_model_folder_tests")
        if not os.path.exists(binary):
            self.skipTest(f"{binary} is not built (target embert_model_folder_tests)")
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "run")
            train.run(args(self.data, out, epochs=2), log=lambda s: None)
            m = load_folder(os.path.join(out, "model-best"))
            tok = Tokenizer(os.path.join(out, "model-best", "vocab.txt"), m.c.max_text_length)
            ds = Dataset(self.data, tok)
            ex = max(ds.examples, key=lambda e: e["len"])
            s = ReferenceSession(m, tok, ex["goal"], ex["instructions"][:-1])
            tensors = {}
            for i, (ids, types) in enumerate(s.tokens):
                tensors[f"instr.{i}.ids"] = torch.tensor(ids, dtype=torch.float32)
                tensors[f"instr.{i}.types"] = torch.tensor(types, dtype=torch.float32)
            c, advances = m.c, 0
            with torch.no_grad():
                for i in range(ex["len"]):
                    t = ex["lo"] + i
                    feats, mask, _ = ds.object_inputs(c, [t])
                    o = s.step(feats[0], mask[0])
                    advances += o["advanced"]
                    k = f"step.{i:03d}."
                    boxes = torch.zeros(c.total_objects, 4)
                    vis = feats[0, :, :c.visual_feature_dim]
                    lo, slot, counts = int(ds.step_det_lo[t]), 0, []
                    for v, n in enumerate(ds.steps["step_view_counts"][t].tolist()):
                        keep = min(n, c.objects_per_view[v])
                        boxes[slot:slot + keep] = ds.dets["det_box"][lo:lo + keep].float() + torch.tensor([0.0, 0.0, 1.0, 1.0])
                        counts.append(float(keep))
                        lo += n
                        slot += c.objects_per_view[v]
                    tensors[k + "features"] = vis.contiguous()
                    tensors[k + "boxes"] = boxes
                    tensors[k + "counts"] = torch.tensor(counts)
                    tensors[k + "pose"] = torch.tensor([float(ds.steps["step_agent_yaw_deg"][t]),
                                                        float(ds.steps["step_horizon_deg"][t])])
                    for name in ("action_logits", "object_logits", "receptacle_logits", "state"):
                        tensors[k + name] = o[name]
                    tensors[k + "next_instruction_logit"] = o["next_instruction_logit"].reshape(1)
                    tensors[k + "decision"] = torch.tensor([o["action"], o["instruction_index"], float(o["advanced"])])
            pdir = os.path.join(d, "parity")
            os.makedirs(pdir)
            os.symlink(os.path.join(out, "model-best"), os.path.join(pdir, "model"))
            safetensors_io.save(tensors, os.path.join(pdir, "episode.safetensors"),
                                metadata={"goal": ex["goal"], "instructions": json.dumps(ex["instructions"][:-1]),
                                          "steps": str(ex["len"]), "advances": str(advances)})
            r = subprocess.run([binary, "--gtest_filter=ParityTest.*"], capture_output=True, text=True,
                               env=dict(os.environ, EMBERT_PARITY_DIR=pdir, EMBERT_PARITY_TOL="1e-4"))
        self.assertEqual(r.returncode, 0, r.stdout[-3000:] + r.stderr[-2000:])
        self.assertIn("[  PASSED  ] 3 tests", r.stdout)


if __name__ == "__main__":
    unittest.main()
