"""Object tags (config object_tags): the fixed class classifier over detection features, and
the tag embedding's starting point.

OSCAR, which EmBERT's encoder comes from, reads each image region's detected class name as a
word beside the region: the tag is an anchor between the words of the instruction and the
region. Our perception gives no class, but its features separate the classes well (a nearest
centroid on standardised features is 93% right on valid_seen, docs/rendering.md). The model's
tag_classifier is that nearest-centroid classifier, fitted here to the training detections and
written as one linear layer:

    logits_k = -|z - mu_k|^2 / T + const,   z = (f - mean) / std
             = (2/T) mu_k . z - |mu_k|^2 / T + const(z)

(the softmax drops the term in |z|^2), with T the temperature at which the mean top
probability on held-out rows equals the held-out accuracy. tag_embedding starts from the word
embeddings of the class names ("TissueBox" -> "tissue box", the mean of its word pieces),
scaled to a fraction of the detection rows' size, so that a region's tag starts near the words
that name it.
"""
import re

import torch


def class_words(name):
    """"TissueBox" -> "tissue box", "CD" -> "cd", "AppleSliced" -> "apple sliced"."""
    return " ".join(w.lower() for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+", name)) or name.lower()


# actions that take no object
NAVIGATION = ("MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown", "Stop")


def target_classes(data):
    """{action name: the names of the classes its steps in `data` target, in class order}, for
    every interaction (an action not in NAVIGATION) with an object target."""
    st = data.steps
    has = st["step_object"].long() >= 0
    rows = data.step_det_lo[has] + st["step_object"].long()[has]
    pairs = set(zip(st["step_action"].long()[has].tolist(), data.dets["det_class"].long()[rows].tolist()))
    out = {}
    for a, name in enumerate(data.actions):
        if name in NAVIGATION:
            continue
        names = [n for k, n in enumerate(data.classes) if n and (a, k) in pairs]
        if names:
            out[name] = names
    return out


def name_classes(config, data):
    """Writes the tag classes' names and each interaction's target classes into `config`."""
    config.object_tag_classes = list(data.classes)
    config.object_tag_targets = target_classes(data)


def sample_rows(data, max_rows, seed):
    """Up to max_rows detection rows of data, without replacement: (features float32, class)."""
    n = data.num_dets
    g = torch.Generator().manual_seed(seed)
    idx = torch.randperm(n, generator=g)[:max_rows] if n > max_rows else torch.arange(n)
    return data.dets["det_features"][idx].float(), data.dets["det_class"][idx].long()


def fit_classifier(feats, classes, num_classes, temperatures=None):
    """Nearest-centroid classifier on standardised features, as (weight [K, d], bias [K],
    temperature, held-out accuracy). Classes without rows get bias -1e4 (never chosen)."""
    half = feats.shape[0] // 2
    f_fit, c_fit, f_val, c_val = feats[:half], classes[:half], feats[half:], classes[half:]
    mean = f_fit.mean(0)
    std = f_fit.std(0).clamp_min(1e-3)
    z = (f_fit - mean) / std
    d = feats.shape[1]
    sums = torch.zeros(num_classes, d).index_add_(0, c_fit, z)
    counts = torch.bincount(c_fit, minlength=num_classes).float()
    present = counts > 0
    mu = sums / counts.clamp_min(1).unsqueeze(1)
    zv = (f_val - mean) / std
    # -|z - mu|^2 up to a per-row constant
    score = 2.0 * zv @ mu.T - (mu * mu).sum(1)
    score[:, ~present] = -1e30
    accuracy = float((score.argmax(1) == c_val).float().mean())
    # the temperature whose mean confidence (top probability) on held-out rows equals the
    # held-out accuracy; the likelihood would pick a nearly flat distribution, since the few
    # wrong rows lie far from their true centroid
    best = None
    for t in temperatures or [2.0 ** (e / 2) for e in range(-4, 25)]:
        confidence = float(torch.softmax(score / t, 1).max(1).values.mean())
        if best is None or abs(confidence - accuracy) < best[0]:
            best = (abs(confidence - accuracy), t)
    t = best[1]
    w = (2.0 / t) * mu / std                                   # [K, d], acts on raw features
    b = -(mu * mu).sum(1) / t - (w * mean).sum(1)
    b[~present] = -1e4
    w[~present] = 0.0
    return w, b, t, accuracy


def setup(model, data, tokenizer, max_rows=400_000, seed=0, scale=0.5, log=print):
    """Sets model's tag layers for the training data `data` (config object_tags must equal the
    number of data.classes): the fixed classifier, and the tag embedding from the class names'
    word embeddings, with its mean row norm `scale` times the mean detection row's."""
    c = model.c
    if c.object_tags != len(data.classes):
        raise SystemExit(f"object_tags {c.object_tags} != the data's {len(data.classes)} classes")
    feats, classes = sample_rows(data, max_rows, seed)
    w, b, t, acc = fit_classifier(feats, classes, c.object_tags)
    bert = model.embert.bert
    emb = bert.embeddings.word_embeddings.weight.detach()
    with torch.no_grad():
        bert.tag_classifier.weight.zero_()
        bert.tag_classifier.weight[:, :c.visual_feature_dim] = w
        bert.tag_classifier.bias.copy_(b)
        rows = []
        for name in data.classes:
            ids = tokenizer.tokenize(class_words(name)) if name else []
            ids = [i for i in ids if i != tokenizer.unk]
            rows.append(emb[ids].mean(0) if ids else torch.zeros(emb.shape[1]))
        tag = torch.stack(rows)                                 # [K, h]
        probe = torch.cat([feats[:2048], torch.zeros(min(2048, feats.shape[0]), 8)], 1)
        obj = bert.img_embedding(bert.img_projection(probe)).norm(dim=1).mean()
        norm = tag.norm(dim=1)
        tag = tag * (scale * obj / norm[norm > 0].mean().clamp_min(1e-6))
        bert.tag_embedding.weight.copy_(tag.T)
    log(f"object tags: {c.object_tags} classes, nearest centroid on {feats.shape[0]} training "
        f"detections, held-out accuracy {acc:.3f}, temperature {t:g}; tag rows at {scale:g}x the "
        f"detection rows' norm ({float(obj):.3f})")
    return {"accuracy": acc, "temperature": t}


def freeze_classifier(model):
    """The classifier stays as fitted: it is the perception's class output, not a trained layer."""
    if model.c.object_tags > 0:
        model.embert.bert.tag_classifier.requires_grad_(False)
