"""Writes a random model folder, an input episode and the reference outputs for the C++ parity test.

usage: python -m embert.parity OUT_DIR [--size small|full] [--steps 40] [--seed S]
                                [--object-heading world|agent] [--int8]
Writes OUT_DIR/model/ (config.json, model.safetensors, vocab.txt) and OUT_DIR/episode.safetensors:
per step t the inputs step.T.{features [N, d_v], boxes [N, 4], counts [4], pose [2]} and the
reference outputs step.T.{action_logits, object_logits, receptacle_logits, next_instruction_logit,
state, decision [action, instruction_index, advanced]} (and object_tags, with tags), and instr.I.ids / instr.I.types; the goal and
instructions are in the metadata as JSON. With --int8 the reference outputs are those of the
int8 simulation (embert.quantize: the model's int8 layers quantised as model/ quantises them), and
OUT_DIR/model-int8/ holds the same weights as a folder with int8 weights.
"""
import argparse
import json
import math
import os

import torch

from . import quantize, safetensors_io
from .agent import ReferenceSession
from .features import object_features
from .make_random_model import make
from .tokenizer import Tokenizer

GOAL = "Put a washed apple in the fridge."
INSTRUCTIONS = [
    "Turn left and walk to the counter, then look down at the apple.",
    "Pick up the apple and rinse it in the sink basin.",
    "Carry the clean apple to the fridge, open it, put the apple inside and close the door.",
]


def make_inputs(c, steps, seed):
    g = torch.Generator().manual_seed(seed + 1000)
    out = []
    for t in range(steps):
        views = []
        for v, cap in enumerate(c.objects_per_view):
            count = int(torch.randint(1 if v == 0 else 0, cap + 1, (1,), generator=g))
            dets = []
            for _ in range(count):
                xy = torch.rand(4, generator=g) * torch.tensor([c.image_width, c.image_height] * 2)
                x1, x2 = sorted([float(xy[0]), float(xy[2])])
                y1, y2 = sorted([float(xy[1]), float(xy[3])])
                box = torch.tensor([x1, y1, x2, y2], dtype=torch.float32)
                feat = torch.relu(torch.randn(c.visual_feature_dim, generator=g))
                dets.append((box, feat))
            views.append(dets)
        yaw = 90.0 * int(torch.randint(0, 4, (1,), generator=g))
        horizon = 15.0 * int(torch.randint(-2, 5, (1,), generator=g))
        out.append((views, yaw, horizon))
    return out


def run_episode(model, tok, inputs):
    c = model.c
    s = ReferenceSession(model, tok, GOAL, INSTRUCTIONS)
    r_ks = model.decoder_r_ks()
    outs = []
    for views, yaw, horizon in inputs:
        feats, mask = object_features(c, views, yaw, horizon)
        outs.append(s.step(feats, mask, r_ks))
    return s, outs


THRESHOLD_LOGIT = math.log(0.75 / 0.25)


def make_model(model_dir, a, seed, **kw):
    """make() (writes the fp32 folder), then with --int8 the int8 simulation of it."""
    model = make(model_dir, a.size, seed, **kw)
    return quantize.quantize_model(model) if a.int8 else model


def choose_episode(model_dir, a):
    """Finds a model seed and next-instruction bias whose episode changes instruction
    min_advances (or one more) times, the first change no earlier than step 3, and no step's
    next-instruction logit within 1e-3 of the threshold (so both sides decide alike).
    Before the first change the trajectory does not depend on the bias, so one run with the
    head switched off gives the candidate biases."""
    vs = 0  # word-embedding rows: just the vocabulary
    keys = dict(object_heading=a.object_heading, mask_empty_memory=a.mask_empty_memory,
                actor_reads_target=a.actor_reads_target, object_tags=a.object_tags)
    for seed in range(a.seed, a.seed + 50):
        if a.min_advances == 0:
            model = make_model(model_dir, a, seed, vocab_size=vs, **keys)
            tok = Tokenizer(os.path.join(model_dir, "vocab.txt"), model.c.max_text_length)
            inputs = make_inputs(model.c, a.steps, seed)
            s, outs = run_episode(model, tok, inputs)
            margin = min(abs(float(o["next_instruction_logit"]) - THRESHOLD_LOGIT) for o in outs)
            if margin > 1e-3:
                return model, tok, inputs, s, outs, None
            continue
        model = make_model(model_dir, a, seed, next_instr_bias=-100.0, vocab_size=vs, **keys)
        tok = Tokenizer(os.path.join(model_dir, "vocab.txt"), model.c.max_text_length)
        inputs = make_inputs(model.c, a.steps, seed)
        _, outs = run_episode(model, tok, inputs)
        base = [float(o["next_instruction_logit"]) + 100.0 for o in outs]
        for t1 in range(3, min(a.steps, 20)):
            before = max(base[:t1])
            if base[t1] < before + 0.1:
                continue
            bias = THRESHOLD_LOGIT - (base[t1] + before) / 2.0
            model = make_model(model_dir, a, seed, next_instr_bias=bias, vocab_size=vs, **keys)
            s, outs = run_episode(model, tok, inputs)
            advances = sum(1 for o in outs if o["advanced"])
            margin = min(abs(float(o["next_instruction_logit"]) - THRESHOLD_LOGIT) for o in outs)
            if a.min_advances <= advances <= a.min_advances + 1 and margin > 1e-3:
                return model, tok, inputs, s, outs, bias
    raise SystemExit("no seed and next-instruction bias give the requested instruction changes")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("--size", default="small", choices=["tiny", "small", "full"])
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--min-advances", type=int, default=2)
    p.add_argument("--object-heading", default="world", choices=["world", "agent"])
    p.add_argument("--mask-empty-memory", action="store_true",
                   help="config decoder_mask_empty_memory: the decoder does not attend to the empty memory")
    p.add_argument("--actor-reads-target", action="store_true",
                   help="config actor_reads_target: the action logits also read the object scorer's choice")
    p.add_argument("--object-tags", type=int, default=0,
                   help="config object_tags: each detection's embedding also reads a class distribution")
    p.add_argument("--int8", action="store_true",
                   help="reference outputs of the int8 simulation; also writes OUT/model-int8 (int8 weights)")
    a = p.parse_args()
    torch.set_num_threads(1)
    model_dir = os.path.join(a.out, "model")
    with torch.inference_mode():
        model, tok, inputs, s, outs, chosen = choose_episode(model_dir, a)
    if a.int8:
        quantize.quantize_folder(model_dir, os.path.join(a.out, "model-int8"))
    c = model.c
    tensors = {}
    for i, (ids, types) in enumerate(s.tokens):
        tensors[f"instr.{i}.ids"] = torch.tensor(ids, dtype=torch.float32)
        tensors[f"instr.{i}.types"] = torch.tensor(types, dtype=torch.float32)
    for t, ((views, yaw, horizon), o) in enumerate(zip(inputs, outs)):
        n = c.total_objects
        feats = torch.zeros(n, c.visual_feature_dim)
        boxes = torch.zeros(n, 4)
        slot = 0
        for v, dets in enumerate(views):
            for i, (box, feat) in enumerate(dets):
                feats[slot + i] = feat
                boxes[slot + i] = box
            slot += c.objects_per_view[v]
        k = f"step.{t:03d}."
        tensors[k + "features"] = feats
        tensors[k + "boxes"] = boxes
        tensors[k + "counts"] = torch.tensor([float(len(d)) for d in views])
        tensors[k + "pose"] = torch.tensor([yaw, horizon])
        tensors[k + "action_logits"] = o["action_logits"]
        tensors[k + "object_logits"] = o["object_logits"]
        if "receptacle_logits" in o:
            tensors[k + "receptacle_logits"] = o["receptacle_logits"]
        tensors[k + "next_instruction_logit"] = o["next_instruction_logit"].reshape(1)
        tensors[k + "state"] = o["state"]
        if "object_tags" in o:
            tensors[k + "object_tags"] = o["object_tags"].float()
        tensors[k + "decision"] = torch.tensor([o["action"], o["instruction_index"], float(o["advanced"])])
    meta = {"goal": GOAL, "instructions": json.dumps(INSTRUCTIONS), "steps": str(a.steps),
            "next_instruction_bias": str(chosen),
            "advances": str(sum(1 for o in outs if o["advanced"]))}
    safetensors_io.save(tensors, os.path.join(a.out, "episode.safetensors"), metadata=meta)
    print(f"wrote {a.out}: size={a.size} object_heading={a.object_heading} "
          f"mask_empty_memory={a.mask_empty_memory} actor_reads_target={a.actor_reads_target} "
          f"object_tags={a.object_tags} int8={a.int8} "
          f"steps={a.steps} bias={chosen} "
          f"advances={meta['advances']}")


if __name__ == "__main__":
    main()
