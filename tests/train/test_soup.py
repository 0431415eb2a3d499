"""embert.soup: the weighted mean of model folders from one starting point."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "train"))

import torch  # noqa: E402

from embert import safetensors_io  # noqa: E402
from embert.make_random_model import make  # noqa: E402
from embert.model_folder import load_folder  # noqa: E402


def tensors(folder):
    return safetensors_io.load(os.path.join(folder, "model.safetensors"))[0]


def run_soup(*args):
    return subprocess.run([sys.executable, "-m", "embert.soup", *args], cwd=os.path.join(ROOT, "train"),
                          capture_output=True, text=True)


class SoupTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.a = os.path.join(self.tmp.name, "a")
        self.b = os.path.join(self.tmp.name, "b")
        make(self.a, size="tiny", seed=1)
        make(self.b, size="tiny", seed=2)

    def tearDown(self):
        self.tmp.cleanup()

    def test_weighted_mean_of_every_tensor_and_a_loadable_folder(self):
        out = os.path.join(self.tmp.name, "soup")
        r = run_soup(out, self.a, self.b, "--weights", "0.25,0.75")
        self.assertEqual(r.returncode, 0, r.stderr)
        ta, tb, ts = tensors(self.a), tensors(self.b), tensors(out)
        self.assertEqual(ts.keys(), ta.keys())
        for k in ta:
            torch.testing.assert_close(ts[k], 0.25 * ta[k] + 0.75 * tb[k], rtol=0, atol=1e-6, msg=k)
        self.assertTrue(any(not torch.equal(ts[k], ta[k]) for k in ta))
        load_folder(out)  # strict load: the folder is a model
        with open(os.path.join(out, "vocab.txt")) as f, open(os.path.join(self.a, "vocab.txt")) as g:
            self.assertEqual(f.read(), g.read())

    def test_a_soup_of_one_model_twice_is_that_model(self):
        out = os.path.join(self.tmp.name, "same")
        self.assertEqual(run_soup(out, self.a, self.a).returncode, 0)
        ta, ts = tensors(self.a), tensors(out)
        for k in ta:
            self.assertTrue(torch.equal(ts[k], ta[k]), k)

    def test_inference_settings_come_from_the_first_folder(self):
        path = os.path.join(self.b, "config.json")
        with open(path) as f:
            c = json.load(f)
        c["next_instruction_threshold"] = 0.125
        with open(path, "w") as f:
            json.dump(c, f)
        out = os.path.join(self.tmp.name, "soup")
        self.assertEqual(run_soup(out, self.a, self.b).returncode, 0)
        with open(os.path.join(out, "config.json")) as f, open(os.path.join(self.a, "config.json")) as g:
            self.assertEqual(json.load(f), json.load(g))

    def test_different_architectures_and_bad_weights_are_refused_by_name(self):
        other = os.path.join(self.tmp.name, "tags")
        make(other, size="tiny", seed=3, object_tags=4)
        out = os.path.join(self.tmp.name, "soup")
        r = run_soup(out, self.a, other)
        self.assertEqual(r.returncode, 2)
        self.assertIn("config.json differs", r.stderr)
        self.assertIn("object_tags", r.stderr)
        self.assertFalse(os.path.exists(out))
        r = run_soup(out, self.a, self.b, "--weights", "0.5,0.6")
        self.assertEqual(r.returncode, 2)
        self.assertIn("sum to 1", r.stderr)
        r = run_soup(out, self.a, self.b, "--weights", "1")
        self.assertEqual(r.returncode, 2)
        self.assertIn("1 values for 2 model folders", r.stderr)
        r = run_soup(out, self.a)
        self.assertEqual(r.returncode, 2)
        self.assertIn("at least 2", r.stderr)
        self.assertFalse(os.path.exists(out))


if __name__ == "__main__":
    unittest.main()
