"""Training across processes (train/embert/distributed.py): 2 local processes under torchrun
(embert.launch, gloo, 1 thread each) with --batch 2 follow the loss curve of 1 process (this
one) with --batch 4 to 1e-3, end at the same weights, and resume exactly; another global batch
gives another curve, and a checkpoint of 2 processes is refused to 1."""
import json
import os
import socket
import subprocess
import sys
import tempfile
import unittest
import uuid

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "train"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from embert import train  # noqa: E402
from embert.data import SEGMENT, Dataset  # noqa: E402
from embert.model_folder import load_folder  # noqa: E402
from shard_writer import write_dataset  # noqa: E402

TOLERANCE = 1e-3
ENV = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "train"), OMP_NUM_THREADS="1")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def trainer_args(data, out, batch, *extra):
    return ["--data", data, "--out", out, "--size", "tiny", "--batch", str(batch), "--lr", "3e-3",
            "--threads", "1", "--log-every", "0", "--epochs", "3", "--vocab-size", "200", *extra]


def train_here(args):
    """The trainer as one process (this one: no WORLD_SIZE in the environment)."""
    train.run(train.parser().parse_args(args), log=lambda s: None)


def launch(procs, args):
    """Runs the trainer in `procs` processes under torchrun, with its own rendezvous port and id
    (so that runs beside it do not join); returns rank 0's output."""
    cmd = [sys.executable, "-m", "embert.launch", "--nnodes", "1", "--nproc_per_node", str(procs),
           "--rdzv_backend", "c10d", "--rdzv_endpoint", f"127.0.0.1:{free_port()}",
           "--rdzv_id", uuid.uuid4().hex, "--monitor_interval", "0.2", "-m", "embert.train", *args]
    r = subprocess.run(cmd, env=ENV, cwd=ROOT, capture_output=True, text=True, timeout=240)
    if r.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} exited {r.returncode}:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r.stdout


def history(out):
    with open(os.path.join(out, "log.jsonl")) as f:
        return [json.loads(line) for line in f]


def curve(h):
    """The loss of every batch, epoch after epoch."""
    return [x for rec in h for x in rec["batch_loss"]]


def max_weight_difference(a, b, every=False):
    """The largest difference between two model folders' weights but the object scorers' output
    biases: they shift every object logit, which the softmax ignores, so their gradient is
    rounding noise that AdamW turns into steps of the learning rate, either way."""
    wa, wb = load_folder(a).state_dict(), load_folder(b).state_dict()
    shift = ("obj_scorer._linear_layers.1.bias", "nav_receptacle_scorer._linear_layers.1.bias")
    return max(float((wa[k] - wb[k]).abs().max()) for k in wa if every or k not in shift)


class DistributedTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.data = os.path.join(cls.tmp.name, "data")
        # 9 examples of 6..30 steps (1 to 3 segments): global batches of 4, 4 and 1, so a rank
        # has fewer segments than the other, or none at all
        write_dataset(cls.data, n_traj=9, shard_size=3, annotations=1, min_len=4, max_len=34, seed=3)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def out(self, name):
        return os.path.join(self.tmp.name, name)

    def test_the_data_gives_ranks_unequal_work(self):
        ds, segments = Dataset(self.data), []
        for epoch in range(3):
            for idx in ds.batches(4, 1, epoch):
                segments.append([-(-max([ds.examples[i]["len"] for i in idx[r::2]], default=0) // SEGMENT)
                                 for r in range(2)])
        self.assertIn(0, [n for pair in segments for n in pair])            # a rank with no examples
        self.assertTrue(any(0 < a < b for a, b in segments))                # fewer than rank 1

    def test_two_processes_follow_one_with_the_same_global_batch(self):
        train_here(trainer_args(self.data, self.out("one"), 4))
        log = launch(2, trainer_args(self.data, self.out("two"), 2))
        self.assertIn("processes=2 global batch=4", log)
        one, two = history(self.out("one")), history(self.out("two"))
        self.assertEqual([r["step"] for r in one], [3, 6, 9])        # the same schedule
        self.assertEqual([r["step"] for r in two], [3, 6, 9])
        self.assertEqual([r["step_examples"] for r in one], [r["step_examples"] for r in two])
        self.assertEqual(len(curve(one)), 9)
        for a, b in zip(curve(one), curve(two)):
            self.assertAlmostEqual(a, b, delta=TOLERANCE)
        print(f"largest batch loss difference: {max(abs(a - b) for a, b in zip(curve(one), curve(two))):.1e}",
              file=sys.stderr)
        for ra, rb in zip(one, two):
            self.assertEqual(set(ra["loss"]), set(rb["loss"]))
            for k, v in ra["loss"].items():
                self.assertAlmostEqual(v, rb["loss"][k], delta=TOLERANCE, msg=k)
        self.assertLess(curve(one)[-1], curve(one)[0])               # it did learn
        self.assertLess(max_weight_difference(os.path.join(self.out("one"), "model-last"),
                                              os.path.join(self.out("two"), "model-last")), 1e-4)
        # the per-rank batch as the global one: another curve, which the comparison tells apart
        train_here(trainer_args(self.data, self.out("small"), 2))
        small = curve(history(self.out("small")))
        self.assertGreater(max(abs(a - b) for a, b in zip(small, curve(two))), 10 * TOLERANCE)

    def test_resume_across_processes_equals_an_uninterrupted_run(self):
        # previous-action dropout: each rank's random draws must resume too
        extra = ("--prev-action-dropout", "0.5")
        launch(2, trainer_args(self.data, self.out("full"), 2, *extra))
        launch(2, trainer_args(self.data, self.out("part"), 2, *extra, "--stop-after", "1"))
        self.assertEqual(len(history(self.out("part"))), 1)
        launch(2, trainer_args(self.data, self.out("part"), 2, *extra, "--resume"))
        full, part = history(self.out("full")), history(self.out("part"))
        self.assertEqual([r["loss"] for r in full], [r["loss"] for r in part])
        self.assertEqual(max_weight_difference(os.path.join(self.out("full"), "model-last"),
                                               os.path.join(self.out("part"), "model-last"), every=True), 0.0)
        # one process cannot take the checkpoint of two over: its global batch and draws differ
        with self.assertRaises(SystemExit) as e:
            train_here(trainer_args(self.data, self.out("part"), 4, "--resume"))
        self.assertIn("2 processes (world size), not 1", str(e.exception))


if __name__ == "__main__":
    torch.set_num_threads(1)
    unittest.main()
