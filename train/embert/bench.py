"""Times the PyTorch reference the way model/ computes a step: language pass cached, visual pass
over [CLS; objects] against the cached text keys/values, decoder step with cached memory
keys/values; fp32 under torch.inference_mode(), vectorised (no Python loops over tokens, heads or
rows); then the same step on PyTorch's own dynamic int8 quantisation of the model
(torch.ao.quantization.quantize_dynamic of every nn.Linear, qint8), the int8 anchor. Inputs follow
model/bench/bench_model.cc.

usage: python -m embert.bench MODEL_DIR [--threads N] [--steps K]   (prints one JSON line)
"""
import argparse
import json
import math
import os
import time

import torch
from torch import nn

from .agent import ReferenceSession
from .features import VIEW_YAW_OFFSET_DEG
from .model_folder import load_folder
from .tokenizer import Tokenizer

GOAL = "Put a clean apple in the fridge."
INSTRUCTION = "Turn left, walk to the sink, pick up the apple and rinse it in the basin."


def bench_inputs(c):
    """Every slot filled, the same values as bench_model.cc. Returns boxes [N, 4], visual
    features [N, d_v], the view of each slot [N]."""
    n = c.total_objects
    i = torch.arange(n * c.visual_feature_dim, dtype=torch.int64)
    vis = ((i * 7919) % 101).float().div(50.0).reshape(n, c.visual_feature_dim)
    s = torch.arange(n)
    x1 = ((s * 37) % 200).float()
    y1 = ((s * 53) % 200).float()
    boxes = torch.stack([x1, y1, x1 + 20 + (s % 7) * 10, y1 + 15 + (s % 5) * 12], 1)
    view = torch.repeat_interleave(torch.arange(4), torch.tensor(c.objects_per_view))
    return boxes, vis, view


def features_vectorised(c, boxes, vis, view, yaw_deg, horizon_deg):
    """object_features() without the Python loop over detections."""
    w, h = float(c.image_width), float(c.image_height)
    cx = (boxes[:, 0] + boxes[:, 2]) / 2
    cy = (boxes[:, 1] + boxes[:, 3]) / 2
    offs = torch.tensor(VIEW_YAW_OFFSET_DEG)[view]
    yaw = torch.deg2rad(c.heading_base_deg(yaw_deg) + offs) + torch.atan((cx / w - 0.5) * 2)
    pitch = -math.radians(horizon_deg) + torch.atan((0.5 - cy / h) * 2)
    box5 = torch.stack([boxes[:, 0] / w, boxes[:, 1] / h, boxes[:, 2] / w, boxes[:, 3] / h,
                        (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1]) / (w * h)], 1) - 0.5
    box5 = torch.nn.functional.normalize(box5, dim=1)
    return torch.cat([vis, yaw.sin()[:, None], yaw.cos()[:, None], pitch.sin()[:, None], box5], 1)


def loaded_blas():
    """The BLAS library this process mapped (PyTorch's matrix products go through it)."""
    with open("/proc/self/maps") as f:
        libs = {line.split()[-1] for line in f if "blas" in line.split()[-1].lower()}
    return ", ".join(sorted(libs)) or "none"


def median_ms(k, f):
    t = []
    for _ in range(k):
        a = time.perf_counter()
        f()
        t.append((time.perf_counter() - a) * 1000.0)
    t.sort()
    return t[len(t) // 2]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=10)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    model = load_folder(a.model)
    c = model.c
    tok = Tokenizer(os.path.join(a.model, "vocab.txt"), c.max_text_length)
    boxes, vis, view = bench_inputs(c)
    mask = torch.ones(c.total_objects)

    def step_ms(m):
        s = ReferenceSession(m, tok, GOAL, [INSTRUCTION])
        r_ks = m.decoder_r_ks()

        def step():
            feats = features_vectorised(c, boxes, vis, view, 90.0, 30.0)
            s.step(feats, mask, r_ks)

        step()
        step()
        return median_ms(a.steps, step), s

    with torch.inference_mode():
        fp32_ms, s = step_ms(model)
        ids, types = s.tokens[0]
        ids_t, types_t = torch.tensor([ids]), torch.tensor([types])
        language_ms = median_ms(max(3, a.steps // 4), lambda: model.language_pass(ids_t, types_t))
    int8_model = torch.ao.quantization.quantize_dynamic(model, {nn.Linear}, dtype=torch.qint8)
    with torch.inference_mode():
        int8_ms, _ = step_ms(int8_model)
    print(json.dumps({"threads": a.threads, "torch_step_ms": fp32_ms, "torch_language_pass_ms": language_ms,
                      "torch_int8_step_ms": int8_ms, "torch_int8_engine": torch.backends.quantized.engine,
                      "text_tokens": len(ids), "torch_version": torch.__version__,
                      "torch_blas": loaded_blas()}))


if __name__ == "__main__":
    main()
