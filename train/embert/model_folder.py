"""Model folders: config.json + model.safetensors + vocab.txt (DESIGN §3)."""
import os

import torch

from . import quantize, safetensors_io
from .config import ModelConfig
from .model import EmBERT

# words the random models' vocabulary spells whole; anything else falls back to characters
COMMON_WORDS = """the a an to of and in on it is at with turn left right go walk move forward
straight head face take pick up put place down into inside onto from then back around table counter
countertop fridge refrigerator microwave sink basin cabinet drawer shelf desk bed sofa couch chair
lamp light floor room kitchen bathroom bedroom apple bread knife butterknife cup mug bowl plate pan
pot potato tomato lettuce egg spoon fork spatula box book pen pencil pillow laptop remote control
cell phone key keys credit card vase statue watch newspaper towel soap bottle spray cloth candle
toilet paper plunger tissue alarm clock cd safe garbage can trash bin dining coffee side stand
open close slice cut heat cool clean wash rinse water toggle switch on off turn look examine hold
carry bring use find across past by near next front behind under over top bottom edge end corner
wall door window stove burner oven toaster dish sponge glass wine pepper salt shaker ladle
until reach reaching arrive step steps stop few two three four five small large white black red
blue yellow green brown silver wooden metal you your yourself that this there where which""".split()


def build_vocab():
    specials = ["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]"]
    chars = [chr(c) for c in range(33, 127) if not chr(c).isupper()]
    words = sorted(set(COMMON_WORDS))
    out = specials + chars + ["##" + ch for ch in chars if ch.isalnum()]
    out += [w for w in words if w not in out] + ["##s", "##ed", "##ing", "##er"]
    return out


def write_folder(model: EmBERT, vocab, out_dir, dtype=torch.float32):
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "config.json"), "w") as f:
        f.write(model.c.to_json())
    with open(os.path.join(out_dir, "vocab.txt"), "w", encoding="utf-8") as f:
        f.write("\n".join(vocab) + "\n")
    tensors = {k: v.detach().cpu().to(dtype) for k, v in model.state_dict().items()}
    safetensors_io.save(tensors, os.path.join(out_dir, "model.safetensors"),
                        metadata={"format": "pt", "producer": "embert.train"})


def load_folder(path):
    """The folder's model; one with int8 weights (embert.quantize) gets Int8Linear layers."""
    with open(os.path.join(path, "config.json")) as f:
        c = ModelConfig.from_json(f.read())
    model = EmBERT(c)
    tensors, _ = safetensors_io.load(os.path.join(path, "model.safetensors"))
    if any(v.dtype == torch.int8 for v in tensors.values()):
        quantize.int8_skeleton(model)
    model.load_state_dict({k: v if v.dtype == torch.int8 else v.float() for k, v in tensors.items()}, strict=True)
    model.eval()
    return model
