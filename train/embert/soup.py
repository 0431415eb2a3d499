"""Weight averaging of model folders ("model soups", Wortsman et al. 2022).

    python3 -m embert.soup OUT DIR_A DIR_B [DIR_C ...] [--weights 0.5,0.5]

Averages the tensors of models fine-tuned from one starting point: they must
share vocab.txt and config.json (but for the inference settings, which come
from the first folder), and every tensor's name and shape. Tensors that are
equal in every input (the fixed tag classifier) come out unchanged. The result
is a model folder embertd loads.
"""
import argparse
import json
import os
import sys

import torch

from . import safetensors_io


def _read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


# config.json keys that only steer inference; the soup takes the first folder's
INFERENCE_KEYS = ("next_instruction_threshold",)


def _architecture(config_text):
    c = json.loads(config_text)
    for k in INFERENCE_KEYS:
        c.pop(k, None)
    return c


def soup(dirs, weights=None):
    """Returns (config_json, vocab_text, tensors) of the weighted mean of `dirs`."""
    if len(dirs) < 2:
        raise ValueError(f"a soup needs at least 2 model folders, got {len(dirs)}")
    weights = [1.0 / len(dirs)] * len(dirs) if weights is None else list(weights)
    if len(weights) != len(dirs):
        raise ValueError(f"--weights has {len(weights)} values for {len(dirs)} model folders")
    if any(w < 0 for w in weights) or abs(sum(weights) - 1.0) > 1e-6:
        raise ValueError(f"--weights must be non-negative and sum to 1, got {weights}")
    config = _read(os.path.join(dirs[0], "config.json"))
    vocab = _read(os.path.join(dirs[0], "vocab.txt"))
    total = None
    for d, w in zip(dirs, weights):
        if _read(os.path.join(d, "vocab.txt")) != vocab:
            raise ValueError(f"{d}/vocab.txt differs from {dirs[0]}/vocab.txt")
        mine, first = _architecture(_read(os.path.join(d, "config.json"))), _architecture(config)
        if mine != first:
            keys = sorted(k for k in set(mine) | set(first) if mine.get(k) != first.get(k))
            raise ValueError(f"{d}/config.json differs from {dirs[0]}/config.json in {keys}")
        tensors, _ = safetensors_io.load(os.path.join(d, "model.safetensors"))
        if total is None:
            total = {k: v.double() * w for k, v in tensors.items()}
            dtypes = {k: v.dtype for k, v in tensors.items()}
            continue
        if tensors.keys() != total.keys():
            missing = sorted(set(total) ^ set(tensors))
            raise ValueError(f"{d}: tensor names differ from {dirs[0]}'s: {missing[:5]}")
        for k, v in tensors.items():
            if v.shape != total[k].shape:
                raise ValueError(f"{d}: tensor {k} has shape {list(v.shape)}, "
                                 f"{dirs[0]}'s has {list(total[k].shape)}")
            total[k] += v.double() * w
    return config, vocab, {k: v.to(dtypes[k]) for k, v in total.items()}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("dirs", nargs="+")
    p.add_argument("--weights", help="comma-separated, one per folder, summing to 1 (default: equal)")
    a = p.parse_args(argv)
    try:
        weights = [float(x) for x in a.weights.split(",")] if a.weights else None
        config, vocab, tensors = soup(a.dirs, weights)
    except (ValueError, OSError) as e:
        print(f"soup: {e}", file=sys.stderr)
        return 2
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "config.json"), "w", encoding="utf-8") as f:
        f.write(config)
    with open(os.path.join(a.out, "vocab.txt"), "w", encoding="utf-8") as f:
        f.write(vocab)
    safetensors_io.save(tensors, os.path.join(a.out, "model.safetensors"),
                        metadata={"format": "pt", "producer": "embert.soup",
                                  "soup_of": ",".join(a.dirs)})
    print(f"soup of {len(a.dirs)} models -> {a.out} ({len(tensors)} tensors)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
