"""Checks of train/embert/quantize.py, the int8 reference of model/src/qgemm.h: the rounding
(ties to even), the scale (max |x| / 127 as a float32 division), the exact integer product, the
int8 folders it writes and reads back, and the converter's --weights int8."""
import os
import sys
import tempfile
import unittest

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "train"))

import torch  # noqa: E402

from embert import quantize, safetensors_io  # noqa: E402
from embert.convert import convert  # noqa: E402
from embert.make_random_model import make  # noqa: E402
from embert.model_folder import load_folder  # noqa: E402

torch.set_num_threads(1)


class QuantizeRowsTest(unittest.TestCase):
    def test_ties_go_to_even_and_scale_is_a_float32_division(self):
        # amax 127: scale 1, so k + 0.5 are ties
        x = torch.tensor([[127.0, 0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 126.5, -126.5]])
        q, s = quantize.quantize_rows(x)
        self.assertEqual(q.tolist(), [[127, 0, 2, 2, 0, -2, -2, 126, -126]])
        self.assertEqual(q.dtype, torch.int8)
        g = torch.Generator().manual_seed(1)
        x = torch.randn(50, 77, generator=g) * 3
        q, s = quantize.quantize_rows(x)
        a = x.numpy()
        scale = np.abs(a).max(axis=1, keepdims=True) / np.float32(127)
        self.assertEqual(scale.dtype, np.float32)
        np.testing.assert_array_equal(s.numpy(), scale)
        np.testing.assert_array_equal(q.numpy(), np.clip(np.rint(a / scale), -127, 127).astype(np.int8))

    def test_zero_row_has_scale_zero_and_codes_zero(self):
        q, s = quantize.quantize_rows(torch.zeros(2, 5))
        self.assertEqual(s.flatten().tolist(), [0.0, 0.0])
        self.assertEqual(q.abs().sum().item(), 0)


class Int8LinearTest(unittest.TestCase):
    def test_product_is_the_exact_integer_sum_dequantised_in_float32(self):
        g = torch.Generator().manual_seed(2)
        lin = torch.nn.Linear(33, 20)
        with torch.no_grad():
            lin.weight.normal_(generator=g)
            lin.bias.normal_(generator=g)
        m = quantize.Int8Linear.from_linear(lin)
        x = torch.randn(7, 33, generator=g)
        y = m(x)
        xq, xs = quantize.quantize_rows(x)
        acc = xq.long() @ m.weight.long().t()  # exact in int64
        want = acc.float() * (xs * m.weight_scale) + lin.bias.detach()
        self.assertTrue(torch.equal(y, want))
        # within the rounding bound of the quantisation: |error| <= sx sw (|xq| + |wq| + 1/2) / 2 per term
        bound = (xs * m.weight_scale) * (0.5 * xq.abs().float() @ torch.ones(33, 20) +
                                         0.5 * torch.ones(7, 33) @ m.weight.abs().float().t() + 0.25 * 33)
        self.assertTrue(bool(((y - lin(x)).abs() <= bound * 1.001 + 1e-6).all()))


class Int8FolderTest(unittest.TestCase):
    def test_folder_holds_codes_and_scales_of_exactly_the_int8_layers(self):
        with tempfile.TemporaryDirectory() as d:
            src, dst = os.path.join(d, "fp32"), os.path.join(d, "int8")
            model = make(src, "tiny", seed=3, actor_reads_target=True)
            quantize.quantize_folder(src, dst)
            tensors, meta = safetensors_io.load(os.path.join(dst, "model.safetensors"))
            self.assertEqual(meta["weights"], "int8")
            int8 = sorted(k[: -len(".weight")] for k, v in tensors.items() if v.dtype == torch.int8)
            want = sorted(n for n, mod in model.named_modules()
                          if isinstance(mod, torch.nn.Linear) and quantize.is_int8_layer(n))
            self.assertEqual(int8, want)
            self.assertIn("embert.bert.encoder.layer.0.attention.self.query", int8)
            self.assertNotIn("embert.bert.img_projection", int8)
            self.assertNotIn("actor._linear_layers.1", int8)
            for name in int8:
                self.assertEqual(tensors[name + ".weight_scale"].dtype, torch.float32)
            # read back: the same modules as quantising the fp32 model in memory
            back = load_folder(dst)
            mem = quantize.quantize_model(load_folder(src))
            for (n1, t1), (n2, t2) in zip(sorted(back.state_dict().items()), sorted(mem.state_dict().items())):
                self.assertEqual(n1, n2)
                self.assertTrue(torch.equal(t1, t2), n1)

    def test_converter_writes_int8_weights(self):
        with tempfile.TemporaryDirectory() as d:
            src = os.path.join(d, "fp32")
            model = make(src, "tiny", seed=4)
            ckpt = os.path.join(d, "ckpt.pt")
            torch.save({"state_dict": model.state_dict()}, ckpt)
            out = os.path.join(d, "out")
            convert(ckpt, out, os.path.join(src, "vocab.txt"), os.path.join(src, "config.json"), int8=True)
            tensors, _ = safetensors_io.load(os.path.join(out, "model.safetensors"))
            q = tensors["embert.bert.encoder.layer.0.intermediate.dense.weight"]
            self.assertEqual(q.dtype, torch.int8)
            want, _ = quantize.quantize_rows(model.state_dict()["embert.bert.encoder.layer.0.intermediate.dense.weight"])
            self.assertTrue(torch.equal(q, want))


if __name__ == "__main__":
    unittest.main()
