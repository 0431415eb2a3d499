"""Linear probes of a model's state h_t: does it carry the action that the policy head misses?

  python3 -m embert.probe MODEL_DIR --train DIR --valid DIR [--hidden 256] [--iters 400]
  python3 -m embert.probe MODEL_DIR --train DIR --valid DIR --cls-attention

Runs the model teacher-forced over the --train and --valid datagen directories, keeps each
step's previous action (the one carried out), h_t and gold action, and fits softmax probes on
--train, reporting their accuracy on both:

  prev             one-hot previous action only (the bigram policy, as a probe)
  prev+state       previous action and h_t
  prev+blind       previous action and h_t computed with every detection removed
  prev+decoder     previous action and the decoder's output, the actor head's input

next to the model's own teacher-forced action accuracy. prev+state well above the model's own
accuracy says the decoder does not use what its state holds; prev+blind near prev+state says that
what it holds comes from the language, not the image; prev+decoder near prev says the decoder
loses it before the actor head. With --hidden H the probes are also fitted
as a one-hidden-layer MLP of width H.
"""
import argparse
import json

import torch
import torch.nn.functional as F

from . import train
from .data import Dataset
from .model_folder import load_folder
from .tokenizer import Tokenizer


def collect(m, ds, cls_id):
    """Teacher-forced pass over ds (train.segment_forward's maths), once with the detections and
    once without (train.blind_segment; the language pass is shared). Returns one tuple for each:
    (previous actions [n], h_t [n, d], gold actions [n], the model's argmax actions [n], the
    decoder outputs [n, d] that the actor head reads)."""
    runs = {False: [[] for _ in range(5)], True: [[] for _ in range(5)]}
    with torch.no_grad():
        for idx in ds.batches(16, 0, 0):
            mems = dict.fromkeys(runs, train.zero_memory(m, len(idx)))
            for seg in ds.batch_tensors(m.c, idx):
                language = train.language_batch(m, seg["ids"], seg["types"], seg["lengths"])
                prev = seg["prev_action"].view(seg["B"], seg["S"])
                for blind, out in runs.items():
                    seen = train.blind_segment(seg) if blind else seg
                    vrows, hs, h_t, h = train.segment_states(m, seen, cls_id, language)
                    dec, mems[blind] = train.decoder_segment(m, prev, h, mems[blind], seg["t0"])
                    dec = dec.reshape(-1, dec.shape[-1])[vrows]
                    chosen = m.action_logits(dec, hs[:, 1:], seen["mask"]).argmax(-1)
                    for part, x in zip(out, (prev.reshape(-1)[vrows], h_t, seg["action"][vrows],
                                             chosen, dec)):
                        part.append(x)
    return tuple(tuple(torch.cat(part) for part in runs[blind]) for blind in (False, True))


def _inputs(prev, states, num_actions, use_state):
    x = F.one_hot(prev, num_actions + 2).float()       # actions, START, PAD
    return torch.cat([x, states], 1) if use_state else x


def fit(train_xy, valid_xy, num_actions, use_state, hidden=0, iters=400, seed=0):
    """Fits a softmax probe (hidden 0) or a ReLU MLP of the action on standardised inputs with
    Adam, full batch. Returns (train accuracy, valid accuracy)."""
    xt, xv = (_inputs(xy[0], xy[1], num_actions, use_state) for xy in (train_xy, valid_xy))
    return fit_xy(xt, train_xy[2], xv, valid_xy[2], num_actions, hidden, iters, seed)


def fit_xy(xt, yt, xv, yv, classes, hidden=0, iters=400, seed=0):
    """fit on given inputs xt [n, d] / xv and labels yt [n] / yv in [0, classes)."""
    torch.manual_seed(seed)
    mu, sd = xt.mean(0), xt.std(0) + 1e-6
    xt, xv = (xt - mu) / sd, (xv - mu) / sd
    if hidden:
        net = torch.nn.Sequential(torch.nn.Linear(xt.shape[1], hidden), torch.nn.ReLU(),
                                  torch.nn.Linear(hidden, classes))
    else:
        net = torch.nn.Linear(xt.shape[1], classes)
    opt = torch.optim.Adam(net.parameters(), 1e-2, weight_decay=1e-4)
    for _ in range(iters):
        opt.zero_grad()
        F.cross_entropy(net(xt), yt).backward()
        opt.step()
    with torch.no_grad():
        return (float((net(xt).argmax(1) == yt).float().mean()),
                float((net(xv).argmax(1) == yv).float().mean()))


def probe(m, tok, train_ds, valid_ds, hidden=0, iters=400):
    m.eval()
    n = m.c.num_actions
    (tr, trb), (va, vab) = collect(m, train_ds, tok.cls), collect(m, valid_ds, tok.cls)
    out = {"train_steps": len(tr[2]), "valid_steps": len(va[2]),
           "model_valid_acc": float((va[3] == va[2]).float().mean())}
    dec_tr, dec_va = (tr[0], tr[4], tr[2]), (va[0], va[4], va[2])
    for name, t, v, use_state in [("prev", tr, va, False), ("prev+state", tr, va, True),
                                  ("prev+blind", trb, vab, True), ("prev+decoder", dec_tr, dec_va, True)]:
        out[name] = dict(zip(("train", "valid"), fit(t, v, n, use_state, 0, iters)))
        if hidden:
            out[name + f" mlp{hidden}"] = dict(zip(("train", "valid"), fit(t, v, n, use_state, hidden, iters)))
    return out


def cls_attention(m, ds, cls_id):
    """Where the visual pass's CLS row attends, teacher-forced over ds (train.visual_batch, one
    unbucketed batch per segment): per layer, the mean share of its attention (averaged over
    heads and steps) on [CLS] itself, on the text rows, on all object rows, and on the row of the
    step's navigation target; and, for scale, the share a CLS attending evenly to the real object
    rows would give that target. Only steps whose navigation target is among the kept detections
    count. h_t = CLS * SEP can carry the target's place only if the CLS row attends to it.

    Also, per layer (0: the object embedding, then each layer's output), how well a linear probe
    reads the target's direction (train.nav_directions: ahead, right, behind, left) from the
    target's own row and from the CLS row, fitted on the even-numbered steps and scored on the
    others ("direction_from_target_row", "direction_from_cls_row"; the most frequent direction
    scores "direction_majority")."""
    layers = len(m.embert.bert.encoder.layer)
    sums = {k: [0.0] * layers for k in ("cls", "text", "objects", "target")}
    even, steps = 0.0, 0
    rows_of = {"target": [[] for _ in range(layers + 1)], "cls": [[] for _ in range(layers + 1)]}
    labels = []
    with torch.no_grad():
        for idx in ds.batches(16, 0, 0):
            for seg in ds.batch_tensors(m.c, idx):
                vrows = seg["valid"].nonzero().squeeze(1)
                cols = train.nav_target_columns(seg)
                has = cols >= 0
                if not bool(has.any()):
                    continue
                kv, text_mask, _ = train.language_batch(m, seg["ids"], seg["types"], seg["lengths"])
                lang = seg["lang"][vrows][has]
                feats, obj_mask, col = seg["feats"][has], seg["mask"][has], cols[has]
                n, n_text = feats.shape[0], kv[0][0].shape[1]
                rows = torch.arange(n)
                labels.append(train.nav_directions(seg, m.c)[has])

                def keep(li, x):
                    rows_of["target"][li].append(x[rows, 1 + col])
                    rows_of["cls"][li].append(x[:, 0])

                def inspect(li, layer, x, k, mask_add):
                    keep(li, x)
                    prob = train.cls_attention_probs(layer, x, k, mask_add)   # [n, 1 + n_text + K]
                    sums["cls"][li] += float(prob[:, 0].sum())
                    sums["text"][li] += float(prob[:, 1:1 + n_text].sum())
                    sums["objects"][li] += float(prob[:, 1 + n_text:].sum())
                    sums["target"][li] += float(prob[rows, 1 + n_text + col].sum())
                x = train.visual_batch(m, cls_id, feats, obj_mask, kv, text_mask, lang, inspect=inspect)
                keep(layers, x)
                even += float((1.0 / obj_mask.sum(1)).sum())
                steps += n
    out = {k: [x / max(steps, 1) for x in v] for k, v in sums.items()}
    out["target_if_even"] = even / max(steps, 1)
    out["steps"] = steps
    if steps >= 2:
        y = torch.cat(labels)
        tr, va = torch.arange(steps) % 2 == 0, torch.arange(steps) % 2 == 1
        for name in ("target", "cls"):
            out[f"direction_from_{name}_row"] = [
                fit_xy(x[tr], y[tr], x[va], y[va], len(train.NAV_DIRECTIONS), iters=300)[1]
                for x in (torch.cat(part) for part in rows_of[name])]
        out["direction_majority"] = float((y[va] == torch.bincount(y[tr]).argmax()).float().mean())
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model")
    p.add_argument("--train", required=True, help="datagen directory the probes are fitted on")
    p.add_argument("--valid", required=True, help="datagen directory they are scored on")
    p.add_argument("--hidden", type=int, default=0, help="also fit MLP probes of this width")
    p.add_argument("--iters", type=int, default=400)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--cls-attention", action="store_true",
                   help="instead of the probes: where the visual pass's CLS row attends on --valid "
                        "(cls_attention); --train is not read")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    m = load_folder(a.model)
    tok = Tokenizer(f"{a.model}/vocab.txt", m.c.max_text_length)
    if a.cls_attention:
        m.eval()
        print(json.dumps(cls_attention(m, Dataset(a.valid, tok), tok.cls), indent=1))
        return
    print(json.dumps(probe(m, tok, Dataset(a.train, tok), Dataset(a.valid, tok), a.hidden, a.iters), indent=1))


if __name__ == "__main__":
    main()
