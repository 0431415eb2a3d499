"""Converts a released-format EmBERT checkpoint (a state_dict with the released key names) to a
model folder that model/ loads: config.json, model.safetensors, vocab.txt.

usage: python -m embert.convert CHECKPOINT OUT_DIR --vocab VOCAB.txt [--config CONFIG.json] [--weights int8]
       [--heads 12] [--mem-len 200] [--dtype F32|F16|BF16]
Without --config the sizes are read off the tensor shapes (attention heads and mem_len, which no
tensor shows, come from the flags).
"""
import argparse
import re

import torch

from .config import ALFRED_ACTIONS, ModelConfig
from .model import build_uninitialized
from .model_folder import write_folder
from .quantize import quantize_folder

# keys the released training code saves that inference does not use
IGNORED = (re.compile(r"^embert\.bert\.pooler\."), re.compile(r"^embert\.cls\."),
           re.compile(r"position_ids$"), re.compile(r"inv_freq$"))


def extract_state_dict(obj):
    """The state_dict inside a checkpoint: bare, or under 'state_dict' / 'model'; prefixes
    'module.' (DataParallel) and 'model.' (Lightning) are removed."""
    for key in ("state_dict", "model"):
        if isinstance(obj, dict) and key in obj and isinstance(obj[key], dict):
            obj = obj[key]
    out = {}
    for k, v in obj.items():
        if not torch.is_tensor(v):
            continue
        for prefix in ("module.", "model."):
            if k.startswith(prefix):
                k = k[len(prefix):]
        out[k] = v
    return {k: v for k, v in out.items() if not any(p.search(k) for p in IGNORED)}


def infer_config(sd, heads=12, mem_len=200):
    p = "embert.bert."
    vocab, hidden = sd[p + "embeddings.word_embeddings.weight"].shape
    layers = 1 + max(int(m.group(1)) for k in sd for m in [re.match(r"embert\.bert\.encoder\.layer\.(\d+)\.", k)] if m)
    dec_layers = 1 + max(int(m.group(1)) for k in sd for m in [re.match(r"state_encoder\.layers\.(\d+)\.", k)] if m)
    dec_heads, head_dim = sd["state_encoder.layers.0.dec_attn.r_w_bias"].shape
    n_actions = sd["state_encoder.word_emb.emb_layers.0.weight"].shape[0] - 2
    actions = ALFRED_ACTIONS if n_actions == len(ALFRED_ACTIONS) else [f"action{i}" for i in range(n_actions)]
    return ModelConfig(
        vocab_size=vocab, hidden_size=hidden, num_hidden_layers=layers, num_attention_heads=heads,
        intermediate_size=sd[p + "encoder.layer.0.intermediate.dense.weight"].shape[0],
        max_position_embeddings=sd[p + "embeddings.position_embeddings.weight"].shape[0],
        type_vocab_size=sd[p + "embeddings.token_type_embeddings.weight"].shape[0],
        visual_feature_dim=sd[p + "img_projection.weight"].shape[1] - 8,
        img_projection_dim=sd[p + "img_projection.weight"].shape[0],
        decoder_layers=dec_layers, decoder_heads=dec_heads, decoder_head_dim=head_dim,
        decoder_inner_size=sd["state_encoder.layers.0.pos_ff.CoreNet.0.weight"].shape[0],
        decoder_mem_len=mem_len,
        action_embedding_dim=sd["state_encoder.word_emb.emb_layers.0.weight"].shape[1],
        actions=list(actions),
        num_object_classes=sd["embert.visual_cls.decoder.weight"].shape[0] if "embert.visual_cls.decoder.weight" in sd else 0,
        has_receptacle_scorer="nav_receptacle_scorer._linear_layers.0.weight" in sd)


def convert(checkpoint, out_dir, vocab_path, config_path=None, heads=12, mem_len=200, dtype=torch.float32,
            int8=False):
    """int8: the int8 layers' weights as I8 codes with F32 scales (embert.quantize), which
    embertd runs with weights = int8."""
    sd = extract_state_dict(torch.load(checkpoint, map_location="cpu"))
    if config_path:
        with open(config_path) as f:
            c = ModelConfig.from_json(f.read())
    else:
        c = infer_config(sd, heads, mem_len)
    model = build_uninitialized(c)
    want = model.state_dict()
    missing = sorted(set(want) - set(sd))
    unexpected = sorted(set(sd) - set(want))
    if missing or unexpected:
        raise SystemExit(f"checkpoint does not match the config: missing {missing[:10]} unexpected {unexpected[:10]}")
    for k, v in want.items():
        if tuple(sd[k].shape) != tuple(v.shape):
            raise SystemExit(f"tensor '{k}' has shape {list(sd[k].shape)}, expected {list(v.shape)}")
    model.load_state_dict({k: v.float() for k, v in sd.items()})
    with open(vocab_path, encoding="utf-8") as f:
        vocab = [line.rstrip("\n") for line in f]
    if len(vocab) > c.vocab_size:
        raise SystemExit(f"{vocab_path}: {len(vocab)} tokens exceed vocab_size {c.vocab_size}")
    write_folder(model, vocab, out_dir, dtype)
    if int8:
        quantize_folder(out_dir, out_dir)
    return c


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("out")
    p.add_argument("--vocab", required=True)
    p.add_argument("--config")
    p.add_argument("--heads", type=int, default=12)
    p.add_argument("--mem-len", type=int, default=200)
    p.add_argument("--dtype", default="F32", choices=["F32", "F16", "BF16"])
    p.add_argument("--weights", default="fp32", choices=["fp32", "int8"],
                   help="int8: write the int8 layers' weights quantised (embert.quantize)")
    a = p.parse_args()
    dt = {"F32": torch.float32, "F16": torch.float16, "BF16": torch.bfloat16}[a.dtype]
    c = convert(a.checkpoint, a.out, a.vocab, a.config, a.heads, a.mem_len, dt, a.weights == "int8")
    print(f"wrote {a.out}: {c.num_hidden_layers}x{c.hidden_size} encoder, {c.decoder_layers} decoder layers")


if __name__ == "__main__":
    main()
