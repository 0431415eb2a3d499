"""Trains the reference EmBERT (model.py, released parameter names) on datagen shards with
teacher forcing, TransformerXL-style: 10-step segments, the state memory of the previous mem_len
h_t carried over from the previous segment and detached.

usage: python3 -m embert.train --data DIR [--valid DIR] --out DIR [--size tiny|small|base|full]
         [--epochs E] [--batch B] [--lr LR] [--seed S] [--no-nav] [--resume] [--threads N]
         [--vocab FILE] [--vocab-size N] [--log-every K] [--max-batches K] [--stop-after K]
         [--object-heading agent|world] [--no-calibrate-threshold] [--device auto|cpu|cuda]

Writes OUT/vocab.txt, OUT/checkpoint.pt after every epoch (model, optimiser, scheduler, RNG,
epoch, step: --resume continues exactly), OUT/log.jsonl (one line per epoch), and the model
folders OUT/model-last and OUT/model-best (best valid action accuracy; last when no --valid)
that embertd loads. With --valid, the exported next_instruction_threshold is the one with the
best F1 on the validation steps (--no-calibrate-threshold keeps 0.75).

Under torchrun (python3 -m embert.launch --nproc_per_node N -m embert.train ...) each of the N
processes trains on its share of every global batch of --batch x N examples, as one process with
that batch would (distributed.py; docs/training.md, "Training across processes").
"""
import argparse
import json
import math
import os
import random
import tempfile
import time

import torch
from torch.nn import functional as F

from . import distributed, tags
from . import vocab as vocab_mod
from .config import ModelConfig
from .data import SEGMENT, Dataset
from .model import EmBERT, init_weights
from .model_folder import load_folder, write_folder
from .tokenizer import Tokenizer


def sized(size, vocab_size, feature_dim, num_classes):
    common = dict(vocab_size=vocab_size, visual_feature_dim=feature_dim, num_object_classes=num_classes)
    if size == "tiny":
        return ModelConfig(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, intermediate_size=64,
                           max_position_embeddings=128, img_projection_dim=24, objects_per_view=[4, 2, 2, 2],
                           decoder_layers=1, decoder_heads=2, decoder_head_dim=8, decoder_inner_size=32,
                           decoder_mem_len=4, action_embedding_dim=8, max_text_length=96, **common)
    if size == "small":
        return ModelConfig(hidden_size=128, num_hidden_layers=3, num_attention_heads=4, intermediate_size=256,
                           max_position_embeddings=128, img_projection_dim=128,
                           objects_per_view=[36, 18, 18, 18], decoder_layers=2, decoder_heads=4,
                           decoder_head_dim=32, decoder_inner_size=256, decoder_mem_len=200,
                           action_embedding_dim=32, max_text_length=128, **common)
    if size == "base":
        return ModelConfig(hidden_size=256, num_hidden_layers=4, num_attention_heads=4, intermediate_size=1024,
                           max_position_embeddings=128, img_projection_dim=256,
                           objects_per_view=[36, 18, 18, 18], decoder_layers=2, decoder_heads=4,
                           decoder_head_dim=64, decoder_inner_size=512, decoder_mem_len=200,
                           action_embedding_dim=64, max_text_length=128, **common)
    if size == "full":
        return ModelConfig(**common)
    raise SystemExit(f"--size {size!r}: expected tiny, small, base or full")


# --- batched forward passes: the same maths as model.py's step-by-step inference -------------

def language_batch(m, ids, types, lengths):
    """ids, types [U, L] right-padded, lengths [U]. Returns per-layer (K, V) [U, L-1, h] of rows
    1..L-1, text_mask [U, L-1] (1 real) and the final state of each last [SEP] row [U, h]."""
    bert = m.embert.bert
    U, L = ids.shape
    x = bert.embeddings(ids, types)
    valid = torch.arange(L, device=ids.device)[None, :] < lengths[:, None]
    mask_add = (~valid).float() * -10000.0
    kv = []
    for layer in bert.encoder.layer:
        att = layer.attention.self
        k, v = att.key(x), att.value(x)
        kv.append((k[:, 1:], v[:, 1:]))
        x = layer(x, k, v, mask_add)
    sep = x[torch.arange(U, device=ids.device), lengths - 1]
    return kv, valid[:, 1:].float(), sep


def cls_attention_probs(layer, x, k, mask_add):
    """The share of each key in the attention of row 0 (the CLS row) of one visual-pass layer,
    averaged over its heads: x [n, Nq, h] the layer's input rows, k [n, Nk, h] its keys,
    mask_add [n, Nk]. Returns [n, Nk] (each row sums to 1); BertLayer.forward's own maths."""
    att = layer.attention.self
    n, _, h = x.shape
    nh = att.heads
    dh = h // nh
    q = att.query(x[:, 0]).view(n, nh, dh)
    scores = torch.einsum("nhd,nkhd->nhk", q, k.view(n, -1, nh, dh)) / math.sqrt(dh) + mask_add[:, None, :]
    return torch.softmax(scores, dim=-1).mean(1)


def visual_batch(m, cls_id, feats, obj_mask, kv, text_mask, lang, target=None, inspect=None):
    """feats [n, N, d_f], obj_mask [n, N]; lang [n] indexes the language batch. Returns [n, 1+N, h];
    with target [n] (each step's object column, -1 for none) also the last layer's CLS attention
    on that object's row [n] (0 where none). inspect(li, layer, x, k, mask_add), when given, sees
    each layer's input rows and keys before the layer runs (probe.cls_attention)."""
    bert = m.embert.bert
    n = feats.shape[0]
    cls_ids = torch.full((n, 1), cls_id, dtype=torch.long, device=feats.device)
    x = torch.cat([bert.embeddings(cls_ids, torch.zeros_like(cls_ids)), m.embed_objects(feats)], dim=1)
    mask = torch.cat([torch.ones(n, 1, device=feats.device), text_mask[lang], obj_mask], dim=1)
    mask_add = (1.0 - mask) * -10000.0
    layers = bert.encoder.layer
    for li, (layer, (kt, vt)) in enumerate(zip(layers, kv)):
        att = layer.attention.self
        kq, vq = att.key(x), att.value(x)
        k = torch.cat([kq[:, :1], kt[lang], kq[:, 1:]], dim=1)
        v = torch.cat([vq[:, :1], vt[lang], vq[:, 1:]], dim=1)
        if inspect is not None:
            inspect(li, layer, x, k, mask_add)
        if target is not None and li == len(layers) - 1:
            prob = cls_attention_probs(layer, x, k, mask_add)
            key = 1 + kt.shape[1] + target.clamp_min(0)
            mass = prob.gather(1, key[:, None]).squeeze(1) * (target >= 0)
        x = layer(x, k, v, mask_add)
    return x if target is None else (x, mass)


def decoder_segment(m, prev_action, h, mem, filled=0):
    """prev_action [B, S] long, h [B, S, d] this segment's states, mem [B, M, d] the previous
    M = mem_len states (zeros at the start, as agent.py), of which the newest `filled` are states
    (the segment's first step index, capped at M). Query i sees exactly the M most recent
    states, its own included, at relative distances M-1..0; with c.decoder_mask_empty_memory,
    not the zero ones. Returns (out [B, S, d], next memory [B, M, d] detached)."""
    se = m.state_encoder
    M = m.c.decoder_mem_len
    B, S, _ = h.shape
    x = se.word_emb(prev_action)
    hall = torch.cat([mem, h], dim=1)                                    # [B, K, d], K = M + S
    K = hall.shape[1]
    dev = h.device
    dist = M + torch.arange(S, device=dev)[:, None] - torch.arange(K, device=dev)[None, :]   # [S, K]
    visible = (dist >= 0) & (dist <= M - 1)
    if m.c.decoder_mask_empty_memory:
        visible = visible & (torch.arange(K, device=dev)[None, :] >= M - min(filled, M))
    ridx = (M - dist).clamp(0, M)                                        # r_k row of that distance
    mask_add = torch.zeros(S, K, device=dev).masked_fill(~visible, float("-inf"))
    pe = se.pos_emb(M + 1)
    for layer in se.layers:
        a = layer.dec_attn
        nh, dh = a.nh, a.dh
        k, v = a.kv_net(hall).chunk(2, dim=-1)
        q = a.q_net(x).view(B, S, nh, dh)
        kh, vh = k.view(B, K, nh, dh), v.view(B, K, nh, dh)
        r = a.r_net(pe).view(M + 1, nh, dh)
        ac = torch.einsum("bind,bjnd->bnij", q + a.r_w_bias, kh)          # [B, nh, S, K]
        bdr = torch.einsum("bind,rnd->bnir", q + a.r_r_bias, r)           # [B, nh, S, M+1]
        bd = bdr.gather(-1, ridx[None, None].expand(B, nh, S, K))
        score = (ac + bd) * (1.0 / math.sqrt(dh)) + mask_add
        prob = torch.softmax(score, dim=-1)
        vec = torch.einsum("bnij,bjnd->bind", prob, vh).reshape(B, S, nh * dh)
        x = a.layer_norm(x + a.o_net(vec))
        x = layer.pos_ff(x)
    return x, hall[:, K - M:].detach()


def visual_bucketed(m, cls_id, feats, obj_mask, kv, text_mask, lang, rows=48, target=None):
    """visual_batch with less padding: steps sorted by their number of detections, in groups of
    about `rows` steps, each group only as wide as its widest step. A step's result does not
    depend on the padding (padded keys get an exact zero attention weight), so this equals
    visual_batch on every real row up to float rounding (the products have other shapes);
    padded rows past a group's width are zero. `target`: as visual_batch."""
    n, K = obj_mask.shape
    if n <= rows:
        return visual_batch(m, cls_id, feats, obj_mask, kv, text_mask, lang, target)
    kept = obj_mask.sum(1)
    order = torch.argsort(kept, stable=True)
    groups = torch.tensor_split(order, -(-n // rows))
    parts, masses = [], []
    for g in groups:
        w = max(int(kept[g].max()), 1)
        hs = visual_batch(m, cls_id, feats[g, :w], obj_mask[g, :w], kv, text_mask, lang[g],
                          None if target is None else target[g])
        if target is not None:
            hs, mass = hs
            masses.append(mass)
        parts.append(F.pad(hs, (0, 0, 0, K - w)))
    back = torch.argsort(order)
    out = torch.cat(parts)[back]
    return out if target is None else (out, torch.cat(masses)[back])


def segment_states(m, seg, cls_id, language=None, target_attention=False):
    """The language and visual passes of a segment, which do not depend on the previous actions:
    (valid rows, object states [n, K, h] with the CLS state first, h_t [n, d], h [B, S, d]).
    `language`: the segment's language_batch when the caller has it already (it does not depend
    on the detections). target_attention: also the last layer's CLS attention on each step's
    navigation target row [n] (0 at steps without one), a fifth element."""
    c = m.c
    B, S = seg["B"], seg["S"]
    vrows = seg["valid"].nonzero().squeeze(1)
    if language is None:
        language = language_batch(m, seg["ids"], seg["types"], seg["lengths"])
    kv, text_mask, sep = language
    lang = seg["lang"][vrows]
    target = nav_target_columns(seg) if target_attention else None
    hs = visual_bucketed(m, cls_id, seg["feats"], seg["mask"], kv, text_mask, lang, target=target)
    if target_attention:
        hs, mass = hs
    h_t = hs[:, 0] * sep[lang]
    h = torch.zeros(B * S, c.hidden_size, device=h_t.device).index_copy(0, vrows, h_t).view(B, S, -1)
    return (vrows, hs, h_t, h, mass) if target_attention else (vrows, hs, h_t, h)


def blind_segment(seg):
    """seg with every detection removed, for segment_states (one empty object column per step,
    so the visual pass costs little; the object heads' slot layout no longer applies)."""
    return dict(seg, feats=torch.zeros_like(seg["feats"][:, :1]), mask=torch.zeros_like(seg["mask"][:, :1]))


def segment_heads(m, seg, vrows, dec, hs, h_t):
    """The heads on the valid rows, object logits in the model's slot layout (empty slots -inf,
    as step-by-step inference)."""
    N = m.c.total_objects
    decoded = dec.reshape(-1, dec.shape[-1])[vrows]   # the actor's input
    out = m.heads(decoded, hs[:, 1:], seg["mask"])
    idx = seg["slots"].masked_fill(seg["slots"] < 0, N)          # empty rows to a dropped column
    for k in ("object_logits", "receptacle_logits"):
        if k in out:
            full = torch.full((idx.shape[0], N + 1), float("-inf"), device=out[k].device)
            out[k] = full.scatter(1, idx, out[k])[:, :N]
    out["state"] = h_t
    out["cls"] = hs[:, 0]   # the visual pass's CLS row, before the product with [SEP]
    out["decoded"] = decoded
    return out


def segment_forward(m, seg, mem, cls_id, target_attention=False):
    """One segment of a batch (data.Dataset.batch_tensors), teacher-forced: each step's previous
    action is seg["prev_action"]. Object rows come compact (each step's detections first,
    seg["slots"] their model slots). Returns (outputs on the valid rows, the compact object
    states [n, K, h], the next memory); with target_attention the outputs also hold
    "cls_target_attention" (segment_states)."""
    states = segment_states(m, seg, cls_id, target_attention=target_attention)
    vrows, hs, h_t, h = states[:4]
    dec, mem = decoder_segment(m, seg["prev_action"].view(seg["B"], seg["S"]), h, mem, seg["t0"])
    out = segment_heads(m, seg, vrows, dec, hs, h_t)
    if target_attention:
        out["cls_target_attention"] = states[4]
    return out, hs[:, 1:], mem


def decode_own_actions(m, seg, states, mem, last):
    """The decoder over a segment's states with the previous action embertd feeds: the model's
    own argmax of the step before (START at an example's first step). states: segment_states'
    (valid rows, object states, h_t, h [B, S, d]) of seg. `last` [B]: the argmax at the previous
    segment's final step (None for the first segment). Runs the decoder once per step. Returns
    (decoder outputs [B, S, d], the next memory, this segment's final argmax [B])."""
    B, S = seg["B"], seg["S"]
    vrows, hs, _, h = states
    prev = seg["prev_action"].view(B, S).clone()
    if last is not None:
        first = prev[:, 0] != m.c.num_actions           # examples that did not start here
        prev[:, 0] = torch.where(first, last, prev[:, 0])
    for i in range(S):
        dec, next_mem = decoder_segment(m, prev, h, mem, seg["t0"])
        # position i sees prev[:, :i + 1] only; examples that have ended keep their previous action
        own = prev[:, i].clone()
        at = (vrows % S == i).nonzero().squeeze(1)
        b = vrows[at] // S
        own[b] = m.action_logits(dec[b, i], hs[at, 1:], seg["mask"][at]).argmax(-1)
        if i + 1 < S:
            prev[:, i + 1] = own
    return dec, next_mem, own


def segment_forward_own_actions(m, seg, mem, cls_id, last):
    """segment_forward on the same (expert) states, with decode_own_actions' previous actions.
    Returns (outputs, the next memory, this segment's final argmax [B])."""
    states = segment_states(m, seg, cls_id)
    dec, mem, last = decode_own_actions(m, seg, states, mem, last)
    vrows, hs, h_t, _ = states
    return segment_heads(m, seg, vrows, dec, hs, h_t), mem, last


def _gold_transitions(data, num_actions):
    """Per example, (previous action, action) of its gold steps, START before the first; the
    previous action is the one carried out (data.py)."""
    act = data.steps["step_action"].long()
    done = data.steps["step_executed_action"].long()
    for e in data.examples:
        a = act[e["lo"]:e["lo"] + e["len"]]
        yield torch.cat([torch.tensor([num_actions]), done[e["lo"]:e["lo"] + e["len"] - 1]]), a


def previous_action_bigram(data, num_actions):
    """The previous-action-only policy: for each previous action (START = num_actions), the most
    frequent next action over the examples' gold steps. A baseline for the action accuracy."""
    counts = torch.zeros(num_actions + 1, num_actions, dtype=torch.long)
    for prev, a in _gold_transitions(data, num_actions):
        counts.index_put_((prev, a), torch.ones_like(a), accumulate=True)
    return counts.argmax(1)


def action_class_weights(data, num_actions, power):
    """Per-action weights of L_A from the examples' gold steps: (mean count / count)^power,
    0 for an action no step takes. power 0 is plain cross-entropy; 1 gives every action the same
    total weight; 0.5 is between. MoveAhead is 57% of ALFRED's expert steps, and a policy trained
    without weights learns to walk whatever it sees (docs/results.md). Cross-entropy with weights
    divides by the batch's total weight, so L_A keeps its scale."""
    counts = torch.zeros(num_actions, dtype=torch.float64)
    for _, a in _gold_transitions(data, num_actions):
        counts += torch.bincount(a[a >= 0], minlength=num_actions).double()
    w = torch.zeros(num_actions, dtype=torch.float64)
    seen = counts > 0
    w[seen] = (counts[seen].mean() / counts[seen]) ** power
    return w.float()


def bigram_accuracy(data, policy, num_actions):
    """Accuracy of a previous_action_bigram policy on the gold steps of `data`."""
    ok = n = 0
    for prev, a in _gold_transitions(data, num_actions):
        ok += int((policy[prev] == a).sum())
        n += a.numel()
    return ok / max(n, 1)


def drop_previous_actions(seg, p, num_actions):
    """Previous-action dropout: each step's previous action becomes START with probability p
    (torch's global generator, so seeded and restored on resume). A policy trained on gold
    previous actions learns mostly "repeat the last action" (MoveAhead follows MoveAhead 77% of
    the time in ALFRED's expert plans) and then ignores what it sees; see docs/training.md."""
    if p <= 0:
        return seg
    prev = seg["prev_action"]
    drop = torch.rand(prev.shape) < p
    return dict(seg, prev_action=torch.where(drop, torch.full_like(prev, num_actions), prev))


def _ce(logits, target, weight=None, total=None):
    """Cross-entropy over the targets >= 0: their mean, or with `total` their sum / total (the
    share of a mean over several ranks' steps; segment_totals)."""
    keep = target >= 0
    if not bool(keep.any()):
        return logits[keep].sum(), 0      # an empty sum: 0, in the graph
    if total is not None:
        ce = F.cross_entropy(logits[keep], target[keep], weight=weight, reduction="sum") / total
        return ce, int(keep.sum())
    return F.cross_entropy(logits[keep], target[keep], weight=weight), int(keep.sum())


NAV_DIRECTIONS = ("ahead", "right", "behind", "left")


def nav_target_columns(seg):
    """Per valid step of a segment, the column of its navigation target among the step's kept
    detections (the compact layout of seg["feats"]), -1 where it has none."""
    vrows = seg["valid"].nonzero().squeeze(1)
    nav = seg["nav"][vrows]
    match = (seg["slots"] == nav[:, None]) & (nav[:, None] >= 0)      # [n, K]
    return torch.where(match.any(1), match.float().argmax(1).long(), torch.full_like(nav, -1).long())


def nav_directions(seg, c):
    """Per valid step of a segment, where its navigation target lies from the agent, from the
    target detection's heading features (object_heading "agent": 0° is the agent's facing,
    positive clockwise): 0 ahead (within 45°), 1 right, 2 behind, 3 left; -100 at steps with no
    navigation target among the kept detections."""
    col = nav_target_columns(seg)
    row = torch.arange(col.shape[0], device=col.device)
    dv = c.visual_feature_dim
    f = seg["feats"][row, col.clamp_min(0)]
    h = torch.rad2deg(torch.atan2(f[:, dv], f[:, dv + 1]))
    bins = torch.div(torch.remainder(h + 45.0, 360.0), 90.0, rounding_mode="floor").long().clamp(0, 3)
    return torch.where(col >= 0, bins, torch.full_like(bins, -100))


class NavDirectionHead(torch.nn.Module):
    """Training only (--nav-direction-loss): a linear read-out that predicts nav_directions from
    the actor's input, the decoder output (--nav-direction-from decoded), from the state h_t
    (state), or from the visual pass's CLS row before h_t = CLS * SEP (cls). Its loss makes that vector carry where the target is, which the actor needs to turn
    the right way; the head itself is not exported."""

    def __init__(self, hidden):
        super().__init__()
        self.linear = torch.nn.Linear(hidden, len(NAV_DIRECTIONS))

    def forward(self, decoded):
        return self.linear(decoded)


def segment_losses(m, seg, out, obj_states, nav=True, action_weight=None, nav_direction=None,
                   cls_attention=0.0, totals=None):
    """The losses of one segment by name. action_weight: per-action weights of L_A
    (action_class_weights), on the logits' device; None for plain cross-entropy. nav_direction:
    (NavDirectionHead, weight, "decoded", "state" or "cls": its input) for the weighted auxiliary term
    "navdir", or None. cls_attention: the weight of "clsatt", the mean over the steps with a
    navigation target of -log(the last layer's CLS attention on its row), which needs the
    outputs of segment_forward(..., target_attention=True). totals: None (each term a mean over
    this segment's steps), or per term the divisor of its sum (segment_totals: the term's share
    of the mean over every rank's segment)."""
    c = m.c
    t = totals or {}
    vrows = seg["valid"].nonzero().squeeze(1)
    L = {}
    if cls_attention > 0:
        has = nav_target_columns(seg) >= 0
        mass = out["cls_target_attention"][has]
        if totals is None or not bool(has.any()):
            L["clsatt"] = cls_attention * (-mass.clamp_min(1e-6).log().mean() if bool(has.any()) else mass.sum())
        else:
            L["clsatt"] = cls_attention * (-mass.clamp_min(1e-6).log().sum() / t["clsatt"])
    if nav_direction is not None:
        head, weight, source = nav_direction
        ce, _ = _ce(head(out[source]), nav_directions(seg, c), total=t.get("navdir"))
        L["navdir"] = weight * ce
    L["action"], _ = _ce(out["action_logits"], seg["action"][vrows], action_weight, t.get("action"))
    L["object"], _ = _ce(out["object_logits"][:, :c.objects_per_view[0]], seg["object"][vrows],
                         total=t.get("object"))
    logit, end = out["next_instruction_logit"], seg["instr_end"][vrows]
    if totals is None:
        L["instr"] = F.binary_cross_entropy_with_logits(logit, end)
    else:
        L["instr"] = F.binary_cross_entropy_with_logits(logit, end, reduction="sum") / t["instr"]
    if nav:
        L["nav"], _ = _ce(out["object_logits"], seg["nav"][vrows], total=t.get("nav"))
    if c.has_receptacle_scorer:
        L["recp"], _ = _ce(out["receptacle_logits"], seg["receptacle"][vrows], total=t.get("recp"))
    if c.num_object_classes > 0:
        cls = seg["cls"]
        real = cls >= 0
        logits = m.embert.visual_cls(obj_states[real])
        L["vrc"], _ = _ce(logits, cls[real], total=t.get("vrc"))
    return L


def loss_terms(c, nav=True, nav_direction=None, cls_attention=0.0):
    """The names of segment_losses' terms, in its order."""
    names = (["clsatt"] if cls_attention > 0 else []) + (["navdir"] if nav_direction is not None else [])
    names += ["action", "object", "instr"] + (["nav"] if nav else [])
    return names + (["recp"] if c.has_receptacle_scorer else []) + (["vrc"] if c.num_object_classes > 0 else [])


def segment_counts(c, seg, names, action_weight=None):
    """Per loss term (names: loss_terms), what its mean divides by over this segment: its steps
    with a target (for a weighted L_A, their weights' sum; for "vrc", the real detections). None
    (no segment on this rank) counts 0 everywhere."""
    if seg is None:
        return [0.0] * len(names)
    vrows = seg["valid"].nonzero().squeeze(1)
    action = seg["action"][vrows]

    def targets(key):
        return seg[key][vrows] >= 0

    n = {"clsatt": lambda: nav_target_columns(seg) >= 0, "navdir": lambda: nav_directions(seg, c) >= 0,
         "action": lambda: action >= 0 if action_weight is None else action_weight[action[action >= 0]],
         "object": lambda: targets("object"), "instr": lambda: seg["valid"],
         "nav": lambda: targets("nav"), "recp": lambda: targets("receptacle"), "vrc": lambda: seg["cls"] >= 0}
    return [float(n[k]().sum()) for k in names]


def segment_totals(world, counts, names):
    """The divisors that make DistributedDataParallel's mean over the ranks of each rank's
    sum / divisor equal one process's mean over the whole segment: the count over every rank /
    the world size (1 where no rank has a target: the term is an empty sum then)."""
    total = world.sum(counts)
    return {k: (n if n > 0 else 1.0) / world.size for k, n in zip(names, total)}


def zero_memory(m, B):
    return torch.zeros(B, m.c.decoder_mem_len, m.c.hidden_size, device=m.state_encoder.inv_freq.device)


def on_device(seg, device):
    """A batch_tensors segment with its tensors on `device` (the data is built on the CPU)."""
    if device.type == "cpu":
        return seg
    return {k: v.to(device, non_blocking=True) if isinstance(v, torch.Tensor) else v for k, v in seg.items()}


def resolve_device(name):
    """--device: "auto" is CUDA when PyTorch sees a GPU, else the CPU."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise SystemExit("--device cuda: PyTorch sees no CUDA device here")
    return torch.device(name)


# --- training ---------------------------------------------------------------------------------

def evaluate(m, data, batch, cls_id, own_actions=True):
    """Accuracy on gold trajectories. Teacher-forced: actions over all steps, objects (argmax of
    the front-view object logits) over the interaction steps with a visible target. With
    own_actions, also the action accuracy when each step's previous action is the model's own
    choice of the step before, as at run time (on the expert's states). action_acc_blind and
    action_acc_own_blind: the same two with every detection removed. The gap between
    action_acc_own and action_acc_own_blind is what the policy takes from what it sees (teacher
    forced, the gold previous action alone predicts most steps). action_recall_own and
    action_share_own: per action, the share of its gold steps that the own-action policy gets
    right, and the share of all steps on which it chooses that action."""
    m.eval()
    act_ok = act_n = obj_ok = obj_n = own_ok = blind_ok = own_blind_ok = 0
    K = m.c.num_actions
    own_confusion = torch.zeros(K, K, dtype=torch.long)   # [gold, chosen]
    instr_p, instr_y = [], []
    with torch.no_grad():
        for idx in data.batches(batch, 0, 0):
            mem, last = zero_memory(m, len(idx)), None
            blind_mem, last_blind = mem, None
            for seg in data.batch_tensors(m.c, idx):
                seg = on_device(seg, mem.device)
                # segment_forward, with the language and visual passes kept for the other
                # decoders; the memory holds states only, so the decoders of one input share it
                prev = seg["prev_action"].view(seg["B"], seg["S"])
                language = language_batch(m, seg["ids"], seg["types"], seg["lengths"])
                states = segment_states(m, seg, cls_id, language)
                vrows, hs, h_t, h = states
                dec, next_mem = decoder_segment(m, prev, h, mem, seg["t0"])
                out = segment_heads(m, seg, vrows, dec, hs, h_t)
                a = seg["action"][vrows]
                blind = blind_segment(seg)

                def choices(decoded, seen=seg, obj=hs):   # the argmax action of each valid step
                    flat = decoded.reshape(-1, decoded.shape[-1])[vrows]
                    return m.action_logits(flat, obj[:, 1:], seen["mask"]).argmax(-1)

                act_ok += int((out["action_logits"].argmax(-1) == a).sum())
                act_n += a.numel()
                # the same with no detections: what the policy takes from vision
                blind_states = segment_states(m, blind, cls_id, language)
                dec_blind, next_blind_mem = decoder_segment(m, prev, blind_states[3], blind_mem, seg["t0"])
                blind_ok += int((choices(dec_blind, blind, blind_states[1]) == a).sum())
                if own_actions:
                    own_dec, _, last = decode_own_actions(m, seg, states, mem, last)
                    chosen = choices(own_dec)
                    own_ok += int((chosen == a).sum())
                    own_confusion.index_put_((a.cpu(), chosen.cpu()), torch.ones_like(a.cpu()),
                                             accumulate=True)
                    # with its own previous actions the gold one no longer gives the answer away:
                    # here the image matters if anywhere
                    own_dec, _, last_blind = decode_own_actions(m, blind, blind_states, blind_mem, last_blind)
                    own_blind_ok += int((choices(own_dec, blind, blind_states[1]) == a).sum())
                mem, blind_mem = next_mem, next_blind_mem
                o = seg["object"][vrows]
                keep = o >= 0
                pred = out["object_logits"][:, :m.c.objects_per_view[0]].argmax(-1)
                obj_ok += int((pred[keep] == o[keep]).sum())
                obj_n += int(keep.sum())
                instr_p.append(torch.sigmoid(out["next_instruction_logit"]))
                instr_y.append(seg["instr_end"][vrows])
    m.train()
    instr_p, instr_y = torch.cat(instr_p), torch.cat(instr_y)
    threshold, f1 = best_threshold(instr_p, instr_y)
    r = {"action_acc": act_ok / max(act_n, 1), "action_acc_blind": blind_ok / max(act_n, 1),
            "object_acc": obj_ok / max(obj_n, 1),
            "steps": act_n, "object_steps": obj_n, "instr_threshold": threshold, "instr_f1": f1,
            "instr_f1_at_0.75": threshold_f1(instr_p, instr_y, 0.75)}
    if own_actions:
        r["action_acc_own"] = own_ok / max(act_n, 1)
        r["action_acc_own_blind"] = own_blind_ok / max(act_n, 1)
        gold, chosen = own_confusion.sum(1), own_confusion.sum(0)
        r["action_recall_own"] = {m.c.actions[k]: round(int(own_confusion[k, k]) / int(gold[k]), 4)
                                  for k in range(K) if gold[k] > 0}
        r["action_share_own"] = {m.c.actions[k]: round(int(chosen[k]) / max(act_n, 1), 4)
                                 for k in range(K) if chosen[k] > 0}
    return r


def threshold_f1(prob, label, threshold):
    """F1 of "this step ends its instruction" (prob > threshold, as embertd advances)."""
    pred = prob > threshold
    tp = int((pred & (label > 0.5)).sum())
    fp = int((pred & (label <= 0.5)).sum())
    fn = int((~pred & (label > 0.5)).sum())
    return 2 * tp / max(2 * tp + fp + fn, 1)


def best_threshold(prob, label):
    """The next-instruction threshold (a multiple of 0.05 in [0.05, 0.95]) with the best F1 on
    teacher-forced steps, and that F1. The head is trained on rare positives (one step per
    instruction), so its probabilities rarely reach the released 0.75."""
    best = (0.75, threshold_f1(prob, label, 0.75))
    for i in range(1, 20):
        t = round(0.05 * i, 2)
        f = threshold_f1(prob, label, t)
        if f > best[1]:
            best = (t, f)
    return best


def _rng_state():
    return {"torch": torch.get_rng_state(), "python": random.getstate()}


def _set_rng_state(s):
    torch.set_rng_state(s["torch"])
    random.setstate(s["python"])


def build(args, data):
    if args.vocab:
        vocab = vocab_mod.read(args.vocab)
    else:
        vocab = vocab_mod.build(data.texts(), args.vocab_size)
    c = sized(args.size, len(vocab), data.feature_dim, len(data.classes))
    c.image_width, c.image_height = int(data.width), int(data.height)
    c.actions = list(data.actions)
    c.object_heading = args.object_heading
    c.decoder_mask_empty_memory = args.mask_empty_memory
    c.actor_reads_target = args.actor_reads_target
    if args.object_tags:
        c.object_tags = len(data.classes)
        tags.name_classes(c, data)
    if args.mem_len:
        c.decoder_mem_len = args.mem_len
    return vocab, c


class SegmentStep(torch.nn.Module):
    """One training segment (segment_forward and segment_losses) as a module, so that
    DistributedDataParallel can wrap it; it holds the model and the auxiliary direction head,
    whose gradients are then averaged over the ranks."""

    def __init__(self, m, cls_id, args, action_weight, nav_direction):
        super().__init__()
        self.m, self.cls_id, self.args, self.action_weight = m, cls_id, args, action_weight
        self.head = nav_direction[0] if nav_direction else None
        self.nav_direction = nav_direction

    def forward(self, seg, mem, totals=None):
        """(losses by name, the next memory, their sum). seg None, a step in which this rank has
        no segment: no losses and a zero sum over every trained parameter, so that each
        parameter's gradient reduction still meets the other ranks'."""
        if seg is None:
            return {}, mem, sum(p.sum() for p in self.parameters() if p.requires_grad) * 0.0
        a = self.args
        out, obj_states, mem = segment_forward(self.m, seg, mem, self.cls_id,
                                               target_attention=a.cls_target_attention > 0)
        L = segment_losses(self.m, seg, out, obj_states, nav=not a.no_nav, action_weight=self.action_weight,
                           nav_direction=self.nav_direction, cls_attention=a.cls_target_attention,
                           totals=totals)
        return L, mem, sum(L.values())


class Loop:
    """What an epoch of training needs (run builds it)."""

    def __init__(self, m, step_fn, opt, sched, data, args, world, names, n_batches):
        self.m, self.step_fn, self.opt, self.sched, self.data = m, step_fn, opt, sched, data
        self.args, self.world, self.names, self.n_batches = args, world, names, n_batches


def rank_segments(data, c, idx, world):
    """This rank's segments of the global batch idx: batch_tensors of its shard, then None (a
    step with nothing for this rank) up to the global batch's segment count, as every rank takes
    the same optimizer steps."""
    mine = world.shard(idx)
    segs = data.batch_tensors(c, mine) if mine else []
    if world.size == 1:
        return segs
    n = -(-max(data.examples[i]["len"] for i in idx) // SEGMENT)
    return segs + [None] * (n - len(segs))


def train_segment(loop, seg, mem):
    """One optimizer step on one segment (None: this rank has none). Returns (losses, the next
    memory, their sum): on several ranks each is this rank's share of the global mean times the
    world size (segment_totals)."""
    a, c, world = loop.args, loop.m.c, loop.world
    if seg is not None:
        seg = on_device(drop_previous_actions(seg, a.prev_action_dropout, c.num_actions), world.device)
    totals = None
    if world.size > 1:
        weight = loop.step_fn.module.action_weight
        totals = segment_totals(world, segment_counts(c, seg, loop.names, weight), loop.names)
    L, mem, loss = loop.step_fn(seg, mem, totals)
    loop.opt.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(loop.m.parameters(), 1.0)
    loop.opt.step()
    return L, mem, loss


def train_epoch(loop, epoch, step, log):
    """One epoch: its record (mean losses over every rank's segments, the loss of each batch,
    step-examples over every rank) and the step count after it."""
    a, world, sched = loop.args, loop.world, loop.sched
    sums, count, n_step_ex, t0 = dict.fromkeys(loop.names + ["loss"], 0.0), 0, 0, time.time()
    batch_sums, batch_counts = [], []
    for bi, idx in enumerate(loop.data.batches(a.batch * world.size, a.seed, epoch)[:loop.n_batches]):
        mem = zero_memory(loop.m, len(world.shard(idx)))
        batch_sums.append(0.0)
        batch_counts.append(0)
        for seg in rank_segments(loop.data, loop.m.c, idx, world):
            L, mem, loss = train_segment(loop, seg, mem)
            n_step_ex += int(seg["valid"].sum()) if seg is not None else 0
            for k, v in L.items():
                sums[k] += float(v) / world.size
            sums["loss"] += float(loss) / world.size
            batch_sums[-1] += float(loss) / world.size
            batch_counts[-1] += 1
            count += 1
        sched.step()
        step += 1
        if a.log_every and (bi + 1) % a.log_every == 0:
            total = world.sum(list(sums.values()) + [n_step_ex])
            dt = time.time() - t0
            log(f"epoch {epoch} batch {bi + 1}/{loop.n_batches} " +
                " ".join(f"{k}={v / count:.4f}" for k, v in sorted(zip(sums, total))) +
                f" lr={sched.get_last_lr()[0]:.2e} step-examples/s={total[-1] / dt:.1f}")
    dt = time.time() - t0
    total = world.sum(list(sums.values()) + batch_sums + [n_step_ex])
    n_step_ex = int(total[-1])
    curve = [v / max(n, 1) for v, n in zip(total[len(sums):-1], batch_counts)]
    rec = {"epoch": epoch, "step": step, "seconds": dt, "step_examples": n_step_ex,
           "step_examples_per_s": n_step_ex / dt,
           "loss": {k: v / max(count, 1) for k, v in zip(sums, total)}, "batch_loss": curve}
    return rec, step


def write_epoch(m, rec, vocab, best, args, log):
    """Rank 0's outputs of an epoch: its line in the log and OUT/log.jsonl, OUT/model-last and,
    when it is the best so far (or always without --valid), OUT/model-best. Returns the best
    score so far."""
    log(json.dumps(rec))
    with open(os.path.join(args.out, "log.jsonl"), "a") as f:
        f.write(json.dumps(rec) + "\n")
    validated = "valid" in rec
    m.eval()
    if validated and args.calibrate_threshold:
        m.c.next_instruction_threshold = rec["valid"]["instr_threshold"]
    write_folder(m, vocab, os.path.join(args.out, "model-last"))
    # the best model by the run-time kind of accuracy (own previous actions), ties (a policy
    # that always walks scores the same in every epoch) broken by the teacher-forced one
    score = [rec["valid"]["action_acc_own"], rec["valid"]["action_acc"]] if validated else None
    if isinstance(best, float):       # a checkpoint from before the run-time accuracy
        best = [float("-inf"), best]
    if not validated or best is None or score > best:
        best = score
        write_folder(m, vocab, os.path.join(args.out, "model-best"))
    m.train()
    return best


def _quiet(_):
    pass


def _tokenizer(vocab, out, max_len, world):
    """The Tokenizer of vocab, which rank 0 writes to OUT/vocab.txt (the other ranks read their
    own copy, so that none reads the file while it is written)."""
    if world.main:
        path = os.path.join(out, "vocab.txt")
        vocab_mod.write(vocab, path)
        return Tokenizer(path, max_len)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "vocab.txt")
        vocab_mod.write(vocab, path)
        return Tokenizer(path, max_len)


def run(args, log=print):
    """Trains as the command line says; returns the list of per-epoch records."""
    if not 0.0 <= args.prev_action_dropout <= 1.0:
        raise SystemExit(f"--prev-action-dropout = {args.prev_action_dropout} is not in [0, 1]")
    if not 0.0 <= args.action_balance <= 2.0:
        raise SystemExit(f"--action-balance = {args.action_balance} is not in [0, 2]")
    if not 0.0 <= args.nav_direction_loss <= 100.0:
        raise SystemExit(f"--nav-direction-loss = {args.nav_direction_loss} is not in [0, 100]")
    if not 0.0 <= args.cls_target_attention <= 100.0:
        raise SystemExit(f"--cls-target-attention = {args.cls_target_attention} is not in [0, 100]")
    if args.mem_len and not 1 <= args.mem_len <= 4096:
        raise SystemExit(f"--mem-len = {args.mem_len} is not in [1, 4096]")
    if not 0.0 <= args.init_std <= 1.0:
        raise SystemExit(f"--init-std = {args.init_std} is not in [0, 1]")
    if args.freeze_encoder and not (args.init or args.resume):
        raise SystemExit("--freeze-encoder needs --init MODEL_DIR (or --resume): a new model's encoder would stay random")
    if args.mem_len and args.init:
        raise SystemExit("--mem-len sets a new model's decoder memory; a --init model keeps its own")
    torch.set_num_threads(args.threads)
    set_blas_threads(args.threads)
    world = distributed.from_environment(resolve_device(args.device))
    if not world.main:
        log = _quiet          # rank 0 speaks for the run
    os.makedirs(args.out, exist_ok=True)
    ckpt_path = os.path.join(args.out, "checkpoint.pt")
    data = Dataset(args.data)
    state = init = None
    added_tags = False
    if args.resume:
        if not os.path.exists(ckpt_path):
            raise SystemExit(f"--resume: no {ckpt_path}")
        state = torch.load(ckpt_path, map_location="cpu")
        ranks = int(state.get("world_size", 1))
        if ranks != world.size:
            # each rank resumes its own random draws, and the global batch is --batch x ranks
            raise SystemExit(f"--resume: the checkpoint was trained by {ranks} processes (world size), "
                             f"not {world.size}; resume it with as many")
        vocab = state["vocab"]
        c = ModelConfig.from_json(state["config"])
        if args.mem_len and args.mem_len != c.decoder_mem_len:
            raise SystemExit(f"--resume: the checkpoint has mem_len {c.decoder_mem_len}, not --mem-len {args.mem_len}")
        frozen = bool(state["args"].get("freeze_encoder", False))
        if frozen != args.freeze_encoder:
            # the optimizer holds the parameters it was built with
            raise SystemExit(f"--resume: the checkpoint was trained {'with' if frozen else 'without'} "
                             f"--freeze-encoder; resume it the same way")
        directed = float(state["args"].get("nav_direction_loss", 0.0)) > 0
        if directed != (args.nav_direction_loss > 0):
            # the optimizer holds the auxiliary head's parameters, or not
            raise SystemExit(f"--resume: the checkpoint was trained {'with' if directed else 'without'} "
                             f"--nav-direction-loss; resume it the same way")
    elif args.init:
        # fine-tuning: the folder's config, vocabulary and weights (--size, --vocab, --object-heading unused)
        init = load_folder(args.init)
        c = init.c
        c.decoder_mask_empty_memory = c.decoder_mask_empty_memory or args.mask_empty_memory
        added_target_actor = args.actor_reads_target and not c.actor_reads_target
        c.actor_reads_target = c.actor_reads_target or args.actor_reads_target
        added_tags = args.object_tags and c.object_tags == 0
        if added_tags:
            c.object_tags = len(data.classes)
        if c.object_tags > 0 and not c.object_tag_classes:
            tags.name_classes(c, data)
        with open(os.path.join(args.init, "vocab.txt"), encoding="utf-8") as f:
            vocab = f.read().splitlines()
    else:
        vocab, c = build(args, data)
    tok = _tokenizer(vocab, args.out, c.max_text_length, world)
    data.tokenize(tok)
    data.check_model(c)
    valid = Dataset(args.valid, tok) if args.valid and world.main else None
    if valid is not None:
        valid.check_model(c)
        valid_bigram = bigram_accuracy(valid, previous_action_bigram(data, c.num_actions), c.num_actions)
    torch.manual_seed(args.seed)
    random.seed(args.seed)
    m = EmBERT(c)          # seeded, on the CPU, then moved
    if args.init_std > 0 and init is None:
        init_weights(m, args.init_std)
    if init is not None:
        missing, _ = m.load_state_dict(init.state_dict(), strict=not (added_target_actor or added_tags))
        new = (("target_actor.",) if added_target_actor else ()) + \
              (("embert.bert.tag_classifier.", "embert.bert.tag_embedding.") if added_tags else ())
        assert all(k.startswith(new) for k in missing), missing
        if added_target_actor:
            # the new head starts as a fresh model's would; everything else is the folder's
            init_weights(m.target_actor, args.init_std or 0.02)
    if c.object_tags > 0 and state is None and (init is None or added_tags):
        tags.setup(m, data, tok, log=log)
    tags.freeze_classifier(m)
    device = world.device
    m.to(device)
    m.train()
    if args.freeze_encoder:
        # the BERT encoder with its object embedding and region classifier (embert.*) stays as
        # loaded: the decoder and the heads learn on fixed states
        for p in m.embert.parameters():
            p.requires_grad_(False)
    nav_direction, trained = None, [p for p in m.parameters() if p.requires_grad]
    if args.nav_direction_loss > 0:
        if c.object_heading != "agent":
            raise SystemExit("--nav-direction-loss needs object_heading \"agent\" (the model's is "
                             f"{c.object_heading!r})")
        head = NavDirectionHead(c.hidden_size)     # after the model's seeded initialisation
        if state is not None and "nav_direction_head" in state:
            head.load_state_dict(state["nav_direction_head"])
        head.to(device)
        nav_direction = (head, args.nav_direction_loss, args.nav_direction_from)
        trained += list(head.parameters())
    opt = torch.optim.AdamW(trained, lr=args.lr, weight_decay=0.01)
    batch = args.batch * world.size           # the global batch
    n_batches = len(data.batches(batch, args.seed, 0))
    if args.max_batches:
        n_batches = min(n_batches, args.max_batches)
    total = max(1, n_batches * args.epochs)
    warm = max(1, int(0.05 * total))
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min((s + 1) / warm, max(0.0, (total - s) / max(1, total - warm))))
    history, epoch0, step, best = [], 0, 0, None
    if state is not None:
        m.load_state_dict(state["model"])     # copies into the parameters, on their device
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        _set_rng_state(state["rng_ranks"][world.rank] if world.size > 1 else state["rng"])
        epoch0, step, best, history = state["epoch"] + 1, state["step"], state["best"], state["history"]
    cls_id = tok.cls
    action_weight = None
    if args.action_balance > 0:
        w = action_class_weights(data, c.num_actions, args.action_balance)
        log("action weights: " + " ".join(f"{a}={float(x):.2f}" for a, x in zip(c.actions, w)))
        action_weight = w.to(device)
    log(f"config: {args.size} hidden={c.hidden_size} layers={c.num_hidden_layers} vocab={c.vocab_size} "
        f"objects_per_view={c.objects_per_view} mem_len={c.decoder_mem_len} "
        f"params={sum(p.numel() for p in m.parameters())} examples={len(data.examples)} "
        f"steps={data.num_steps} batches/epoch={n_batches} threads={args.threads} device={device}"
        + (f" processes={world.size} global batch={batch}" if world.size > 1 else ""))
    if world.size > 1 and state is None:
        # previous-action dropout draws other steps' coins on each rank
        torch.manual_seed(args.seed + 1000003 * world.rank)
    step_fn = distributed.wrap(SegmentStep(m, cls_id, args, action_weight, nav_direction), world)
    names = loss_terms(c, not args.no_nav, nav_direction, args.cls_target_attention)
    last = args.epochs if not args.stop_after else min(args.epochs, epoch0 + args.stop_after)
    loop = Loop(m, step_fn, opt, sched, data, args, world, names, n_batches)
    for epoch in range(epoch0, last):
        rec, step = train_epoch(loop, epoch, step, log)
        if valid is not None:
            rec["valid"] = evaluate(m, valid, batch, cls_id)
            rec["valid"]["action_acc_bigram"] = valid_bigram   # the previous-action-only baseline
        history.append(rec)
        rng = world.gather(_rng_state())      # each rank's random draws, to resume them all
        if world.main:
            best = write_epoch(m, rec, vocab, best, args, log)
            tmp = ckpt_path + ".tmp"
            torch.save({"model": m.state_dict(), "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                        "rng": rng[0], "epoch": epoch, "step": step, "best": best, "history": history,
                        "config": c.to_json(), "vocab": vocab, "args": vars(args),
                        **({"world_size": world.size, "rng_ranks": rng} if world.size > 1 else {}),
                        **({"nav_direction_head": nav_direction[0].state_dict()} if nav_direction else {})}, tmp)
            os.replace(tmp, ckpt_path)
        world.barrier()
    return history


def blas_library():
    """The BLAS shared library this process loaded (PyTorch's matrix products go through it)."""
    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "blas" in line.split()[-1].lower()}
    except OSError:
        return "unknown"
    return ", ".join(sorted(libs)) or "none found"


def set_blas_threads(n):
    """PyTorch here is built for a generic BLAS, so torch.set_num_threads does not reach an
    OpenBLAS loaded in its place, which would start its own threads next to PyTorch's."""
    import ctypes
    for lib in blas_library().split(", "):
        if "openblas" in lib.lower():
            try:
                ctypes.CDLL(lib).openblas_set_num_threads(int(n))
            except (OSError, AttributeError):
                pass


def keep_freed_memory():
    """glibc returns large freed blocks to the kernel (mmap), so every large activation tensor is
    page-faulted in afresh; on this VM that cost ~100 ms per 12 MB. Keep freed memory instead."""
    try:
        import ctypes
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-4, 0)            # M_MMAP_MAX: no mmap allocations
        libc.mallopt(-1, 2 ** 31 - 1)  # M_TRIM_THRESHOLD: never trim the heap
    except OSError:
        pass


def parser():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, action="append",
                   help="datagen output directory (training split); repeat to train on several "
                        "(e.g. the expert's and DAgger rollouts)")
    p.add_argument("--valid", help="datagen output directory of gold valid_seen trajectories")
    p.add_argument("--out", required=True)
    p.add_argument("--size", default="small", choices=["tiny", "small", "base", "full"])
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--batch", type=int, default=16, help="examples (trajectory, annotation) per batch")
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--no-nav", action="store_true", help="no navigation-target loss")
    p.add_argument("--action-balance", type=float, default=0.0, metavar="POWER",
                   help="weigh each action's L_A by (mean count / its count)^POWER over the training "
                        "steps: 0 plain cross-entropy, 1 every action the same total weight")
    p.add_argument("--nav-direction-loss", type=float, default=0.0, metavar="WEIGHT",
                   help="an auxiliary loss, this weight: the decoder output predicts where the "
                        "navigation target lies (ahead, right, behind, left); needs object_heading agent")
    p.add_argument("--nav-direction-from", default="decoded", choices=["decoded", "state", "cls"],
                   help="the auxiliary direction head reads the decoder output (the actor's input), "
                        "the state h_t, or the CLS row h_t is made from (before the product with [SEP])")
    p.add_argument("--cls-target-attention", type=float, default=0.0, metavar="WEIGHT",
                   help="an auxiliary loss, this weight: -log of the visual pass's last-layer CLS "
                        "attention on the navigation target's row, so that h_t pools the target")
    p.add_argument("--prev-action-dropout", type=float, default=0.0,
                   help="probability that a training step's previous action is replaced by START")
    p.add_argument("--object-heading", default="agent", choices=["agent", "world"],
                   help="frame of the objects' heading feature (config.json object_heading): agent "
                        "(relative to the agent's facing) or world (DESIGN §3, as released)")
    p.add_argument("--mask-empty-memory", action="store_true",
                   help="config decoder_mask_empty_memory: the decoder does not attend to the memory's "
                        "empty slots (with --init, turns it on for the folder's model)")
    p.add_argument("--object-tags", action="store_true",
                   help="config object_tags: each detection's embedding also reads a class distribution "
                        "from a nearest-centroid classifier fitted to --data's detections (embert.tags; "
                        "with --init, adds the tag layers to the folder's model)")
    p.add_argument("--actor-reads-target", action="store_true",
                   help="config actor_reads_target: the action logits also read the detections' rows "
                        "pooled by the object scorer's softmax (with --init, adds that head to the "
                        "folder's model)")
    p.add_argument("--init-std", type=float, default=0.02,
                   help="a new model's weights: normal(0, STD) as BERT and TransformerXL initialise "
                        "(0: torch's default initialisation, which the models of sessions 2-5 had)")
    p.add_argument("--freeze-encoder", action="store_true",
                   help="with --init: train only the decoder and the heads, on the folder's encoder")
    p.add_argument("--mem-len", type=int, default=0,
                   help="config decoder_mem_len of a new model: the states the action decoder attends to "
                        "(0: the size's value, 200 for small)")
    p.add_argument("--no-calibrate-threshold", dest="calibrate_threshold", action="store_false",
                   help="export the released next-instruction threshold 0.75 instead of the one "
                        "with the best F1 on --valid")
    p.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    p.add_argument("--init", help="start from this model folder's weights, config and vocabulary "
                                  "(fine-tuning, e.g. on DAgger rollouts) instead of a fresh model")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"],
                   help="where the model trains: auto = CUDA when PyTorch sees a GPU, else the CPU")
    p.add_argument("--vocab", help="a standard vocab.txt instead of building one from --data")
    p.add_argument("--vocab-size", type=int, default=4000, help="size of the built vocabulary")
    p.add_argument("--log-every", type=int, default=20, help="batches between log lines (0: none)")
    p.add_argument("--stop-after", type=int, default=0,
                   help="stop after this many epochs of this invocation (continue with --resume; "
                        "the schedule still spans --epochs)")
    p.add_argument("--max-batches", type=int, default=0, help="batches per epoch (0: all)")
    return p


def main():
    a = parser().parse_args()
    for name in ("epochs", "batch", "threads", "vocab_size"):
        if getattr(a, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} is {getattr(a, name)}; it must be >= 1")
    if not a.lr > 0:
        raise SystemExit(f"--lr is {a.lr}; it must be > 0")
    keep_freed_memory()
    blas = blas_library()
    if os.environ.get("RANK", "0") == "0":       # torchrun's other ranks load the same
        print(f"BLAS: {blas}")
        if "openblas" not in blas.lower() and "mkl" not in blas.lower() and "blis" not in blas.lower():
            print("warning: PyTorch uses the reference (netlib) BLAS here, ~40x slower than OpenBLAS: "
                  "put a directory with OpenBLAS's libblas.so.3 on LD_LIBRARY_PATH (docs/training.md)")
    run(a)
    distributed.leave()


if __name__ == "__main__":
    main()
