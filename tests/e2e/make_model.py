"""Writes a random model folder whose visual_feature_dim is embert-sim's 256.

scripts/make-random-model's tiny/small sizes use 16/32-float features, which
the simulator's perception (256 floats) cannot feed; this is the same model
with the perception's feature size and the full per-view object counts.

usage: make_model.py DIR [--size tiny|small] [--seed S] [--next-instr-bias B]
"""
import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "train"))

import torch  # noqa: E402

from embert.config import sized  # noqa: E402
from embert.model import build_uninitialized, random_init  # noqa: E402
from embert.model_folder import build_vocab, write_folder  # noqa: E402


def make(out_dir, size="small", seed=0, next_instr_bias=None):
    vocab = build_vocab()
    c = sized(size, len(vocab))
    c.visual_feature_dim = 256
    c.objects_per_view = [36, 18, 18, 18]
    model = build_uninitialized(c)
    random_init(model, seed)
    if next_instr_bias is not None:
        with torch.no_grad():
            model.start_instr_predictor._linear_layers[1].bias.fill_(next_instr_bias)
    model.eval()
    write_folder(model, vocab, out_dir, torch.float32)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dir")
    p.add_argument("--size", default="small", choices=["tiny", "small"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--next-instr-bias", type=float, default=None)
    a = p.parse_args()
    torch.set_num_threads(1)
    make(a.dir, a.size, a.seed, a.next_instr_bias)
    print(f"wrote {a.dir} (size={a.size} seed={a.seed}, visual_feature_dim=256)")


if __name__ == "__main__":
    main()
