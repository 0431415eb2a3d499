"""Writes a loadable model folder with deterministic random weights.

usage: make_random_model.py DIR [--size tiny|small|full] [--seed S] [--dtype F32|F16|BF16]
                             [--action-bias NAME=LOGIT ...] [--tag-classes A,B,...]
                             [--tag-targets ACTION=A+B ...]
"""
import argparse

import torch

from .config import sized
from .model import build_uninitialized, random_init
from .model_folder import build_vocab, write_folder

DTYPES = {"F32": torch.float32, "F16": torch.float16, "BF16": torch.bfloat16}


def make(out_dir, size="small", seed=0, dtype="F32", next_instr_bias=None, vocab_size=None,
         object_heading="world", mask_empty_memory=False, actor_reads_target=False,
         action_bias=None, object_tags=0, tag_classes=None, tag_targets=None):
    """vocab_size: rows of the word embedding (default: 30522 at full size, else the vocabulary).
    object_heading, mask_empty_memory, actor_reads_target: the config keys of those names
    (decoder_mask_empty_memory for the second); object_tags: that key. action_bias: {action name: logit added to the
    actor's output bias}, for tests that need a model that prefers one action. tag_classes: the
    tag classes' names (object_tag_classes; sets object_tags to their number), tag_targets:
    object_tag_targets ({action name: [class names]})."""
    vocab = build_vocab()
    c = sized(size, len(vocab))
    c.object_heading = object_heading
    c.decoder_mask_empty_memory = mask_empty_memory
    c.actor_reads_target = actor_reads_target
    c.object_tags = object_tags
    if tag_classes:
        c.object_tags = len(tag_classes)
        c.object_tag_classes = list(tag_classes)
        c.object_tag_targets = dict(tag_targets or {})
    if vocab_size is not None:
        c.vocab_size = max(vocab_size, len(vocab))
    model = build_uninitialized(c)
    random_init(model, seed)
    if next_instr_bias is not None:
        with torch.no_grad():
            # a steeper next-instruction head so that the episode crosses the threshold
            model.start_instr_predictor._linear_layers[1].weight.mul_(8.0)
            model.start_instr_predictor._linear_layers[1].bias.fill_(next_instr_bias)
    for name, logit in (action_bias or {}).items():
        if name not in c.actions:
            raise ValueError(f"--action-bias: unknown action {name!r}; the actions are {c.actions}")
        with torch.no_grad():
            model.actor._linear_layers[1].bias[c.actions.index(name)] += logit
    model.eval()
    write_folder(model, vocab, out_dir, DTYPES[dtype])
    return model


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dir")
    p.add_argument("--size", default="small", choices=["tiny", "small", "full"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--dtype", default="F32", choices=sorted(DTYPES))
    p.add_argument("--vocab-size", type=int, default=None,
                   help="word-embedding rows (default 30522 at full size, else the vocabulary)")
    p.add_argument("--action-bias", action="append", default=[], metavar="NAME=LOGIT",
                   help="add LOGIT to the actor's bias for action NAME (repeatable)")
    p.add_argument("--tag-classes", default="",
                   help="comma-separated tag class names: the model gets object tags, one per name")
    p.add_argument("--tag-targets", action="append", default=[], metavar="ACTION=A+B",
                   help="the classes ACTION targets, '+'-separated (repeatable)")
    a = p.parse_args()
    bias = {}
    for item in a.action_bias:
        name, sep, logit = item.partition("=")
        try:
            bias[name] = float(logit)
        except ValueError:
            sep = ""
        if not sep:
            p.error(f"--action-bias {item!r}: expected NAME=LOGIT, e.g. MoveAhead=6")
    targets = {}
    for item in a.tag_targets:
        name, sep, classes = item.partition("=")
        if not sep or not classes:
            p.error(f"--tag-targets {item!r}: expected ACTION=A+B, e.g. PickupObject=Apple+Mug")
        targets[name] = classes.split("+")
    torch.set_num_threads(1)
    try:
        make(a.dir, a.size, a.seed, a.dtype, vocab_size=a.vocab_size, action_bias=bias,
             tag_classes=a.tag_classes.split(",") if a.tag_classes else None,
             tag_targets=targets)
    except ValueError as e:
        p.error(str(e))
    print(f"wrote {a.dir} (size={a.size} seed={a.seed} dtype={a.dtype})")


if __name__ == "__main__":
    main()
