"""int8 quantisation exactly as model/ does it (model/src/qgemm.h), to produce int8 model folders
and to simulate the C++ int8 step in PyTorch.

Weights per output row, symmetric: scale = max|w| / 127, q = round(w / scale) clamped to
[-127, 127]; activations per row at run time, the same way. round is to nearest, ties to even
(torch.round, C++ nearbyint under the default rounding mode), and a row of zeros has scale 0 and
codes 0. A product is the exact integer sum acc = sum_k xq * wq, then
y = float32(acc) * (scale_x * scale_w) + bias, each float32 operation rounded on its own.

A folder with int8 weights stores each int8 layer's `NAME.weight` as I8 [out, in] and its scales
as F32 `NAME.weight_scale` [out]; every other tensor as before.

usage: python -m embert.quantize SRC_DIR DST_DIR   (writes DST_DIR with int8 weights)
"""
import argparse
import os
import re
import shutil

import torch
from torch import nn

from . import safetensors_io

# The Linear layers that run int8 (module names; C++: kInt8Able in model/src/weights.cc): the
# encoder's (both passes) and the object-row heads' hidden layers. The others stay fp32
# (docs/model.md, "int8 inference"): the object embedding (perception features beside unit-scale
# geometry in one row), the decoder and the heads on its row (one row a session: little time to
# save), the logit layers (`*._linear_layers.1`), r_net (it only feeds
# a table computed at load), the previous-action projection, the object tags' classifier and
# embedding, and the training-only visual_cls.
INT8_LAYERS = re.compile(
    r"embert\.bert\.encoder\.layer\.\d+\.(attention\.self\.(query|key|value)|attention\.output\.dense|"
    r"intermediate\.dense|output\.dense)"
    r"|(obj_scorer|nav_receptacle_scorer)\._linear_layers\.0")


def is_int8_layer(name):
    return INT8_LAYERS.fullmatch(name) is not None


def quantize_rows(x):
    """x [..., in] float32 -> (codes int8 [..., in], scales float32 [..., 1]), per last-dim row."""
    x = x.float()
    amax = x.abs().amax(dim=-1, keepdim=True)
    # a true division by a tensor (not by a Python scalar, which torch may turn into a multiply)
    scale = amax / torch.full_like(amax, 127.0)
    safe = torch.where(scale > 0, scale, torch.ones_like(scale))
    q = torch.round(x / safe).clamp_(-127, 127)
    q = torch.where(scale > 0, q, torch.zeros_like(q))
    return q.to(torch.int8), scale


def int8_matmul(x, codes, scale, bias=None):
    """y = dequant(quantize_rows(x) @ codes^T): x [..., in] float32, codes int8 [out, in], scale
    float32 [out]. The integer sums are exact in float64 (each |product sum| < 2^53)."""
    xq, xs = quantize_rows(x)
    acc = torch.matmul(xq.double(), codes.double().t())
    y = acc.float() * (xs * scale.float())
    return y + bias if bias is not None else y


class Int8Linear(nn.Module):
    """nn.Linear on int8 weights: `weight` int8 [out, in], `weight_scale` float32 [out] (buffers,
    so the state dict holds the folder's tensors), optional float `bias`."""

    def __init__(self, in_features, out_features, bias=True):
        super().__init__()
        self.in_features, self.out_features = in_features, out_features
        self.register_buffer("weight", torch.zeros(out_features, in_features, dtype=torch.int8))
        self.register_buffer("weight_scale", torch.zeros(out_features))
        self.bias = nn.Parameter(torch.zeros(out_features)) if bias else None

    @classmethod
    def from_linear(cls, lin):
        m = cls(lin.in_features, lin.out_features, lin.bias is not None)
        q, s = quantize_rows(lin.weight.detach())
        m.weight.copy_(q)
        m.weight_scale.copy_(s[:, 0])
        if lin.bias is not None:
            m.bias.data.copy_(lin.bias.detach().float())
        return m

    def forward(self, x):
        return int8_matmul(x, self.weight, self.weight_scale, self.bias)


def _int8_slots(model):
    """(parent module, attribute, name) of every Linear that runs int8."""
    for name, mod in list(model.named_modules()):
        if isinstance(mod, (nn.Linear, Int8Linear)) and is_int8_layer(name):
            parent_name, _, attr = name.rpartition(".")
            yield model.get_submodule(parent_name) if parent_name else model, attr, name


def quantize_model(model):
    """Replaces, in place, each int8 layer's nn.Linear by its Int8Linear (weights quantised as
    C++ quantises them at load). Returns the model."""
    for parent, attr, _ in _int8_slots(model):
        lin = getattr(parent, attr)
        if isinstance(lin, nn.Linear):
            setattr(parent, attr, Int8Linear.from_linear(lin))
    return model


def int8_skeleton(model):
    """Replaces each int8 layer's nn.Linear by an empty Int8Linear (to load an int8 state dict)."""
    for parent, attr, _ in _int8_slots(model):
        lin = getattr(parent, attr)
        if isinstance(lin, nn.Linear):
            setattr(parent, attr, Int8Linear(lin.in_features, lin.out_features, lin.bias is not None))
    return model


def quantize_tensors(tensors):
    """A state dict (name -> tensor) with each int8 layer's float `NAME.weight` replaced by its I8
    codes and a F32 `NAME.weight_scale`; the other tensors as they are."""
    out = {}
    for name, t in tensors.items():
        layer, _, kind = name.rpartition(".")
        if kind == "weight" and is_int8_layer(layer):
            if t.dtype == torch.int8:
                raise ValueError(f"tensor {name!r} is already int8")
            q, s = quantize_rows(t.float())
            out[name] = q
            out[name + "_scale"] = s[:, 0].contiguous()
        else:
            out[name] = t
    return out


def quantize_folder(src, dst):
    """Writes dst (may be src): src's config.json and vocab.txt, and its weights through
    quantize_tensors."""
    tensors, metadata = safetensors_io.load(os.path.join(src, "model.safetensors"))
    out = quantize_tensors(tensors)
    os.makedirs(dst, exist_ok=True)
    for f in ("config.json", "vocab.txt"):
        if not os.path.exists(os.path.join(dst, f)) or not os.path.samefile(os.path.join(src, f), os.path.join(dst, f)):
            shutil.copyfile(os.path.join(src, f), os.path.join(dst, f))
    safetensors_io.save(out, os.path.join(dst, "model.safetensors"), metadata=dict(metadata, weights="int8"))


def main():
    p = argparse.ArgumentParser(description="Writes a model folder with int8 weights (model/src/qgemm.h).")
    p.add_argument("src")
    p.add_argument("dst")
    a = p.parse_args()
    quantize_folder(a.src, a.dst)
    print(f"wrote {a.dst} (int8 weights)")


if __name__ == "__main__":
    main()
