"""Writes small synthetic datagen directories ("embert-datagen-1", docs/training.md) for the
trainer tests, with train/embert/safetensors_io.py."""
import json
import os

import torch

from embert import safetensors_io
from embert.config import ALFRED_ACTIONS

WORDS = ["walk", "to", "the", "counter", "pick", "up", "apple", "turn", "left", "right", "put", "it",
         "in", "fridge", "open", "close", "sink", "knife", "slice", "bread", "go", "forward"]


def write_dataset(out, n_traj=6, shard_size=4, feature_dim=16, seed=0, min_len=5, max_len=24,
                  n_classes=6, annotations=2, max_dets=(6, 3, 3, 3), executed=False):
    """Trajectories whose gold actions follow from the inputs (the action is the index of the
    front view's first detection's largest feature, modulo the number of actions), so a model
    can learn them. executed=True also writes step_executed_action, as a DAgger rollout does: on
    about a third of the steps another action than the label was carried out. Returns the
    manifest."""
    g = torch.Generator().manual_seed(seed)
    os.makedirs(out, exist_ok=True)
    classes = [""] + [f"Class{i}" for i in range(1, n_classes)]
    shards = []
    for k, t0 in enumerate(range(0, n_traj, shard_size)):
        trajs, st = [], {n: [] for n in ["view_counts", "action", "object", "nav", "recp", "instr",
                                         "instr_end", "yaw", "hor", "executed"]}
        feats, boxes, areas, cls = [], [], [], []
        traj_steps, step_dets = [0], [0]
        for ti in range(t0, min(n_traj, t0 + shard_size)):
            T = int(torch.randint(min_len, max_len + 1, (1,), generator=g))
            n_sub = int(torch.randint(1, 4, (1,), generator=g))
            cuts = sorted(torch.randperm(T - 2, generator=g)[:n_sub - 1].add(1).tolist())
            anns = []
            for a in range(annotations):
                def sentence():
                    n = int(torch.randint(3, 8, (1,), generator=g))
                    return " ".join(WORDS[int(i)] for i in torch.randint(0, len(WORDS), (n,), generator=g)) + "."
                anns.append({"goal": sentence(), "instructions": [sentence() for _ in range(n_sub)]})
            trajs.append({"name": f"synthetic/{ti}/trial", "task_type": "pick_and_place_simple",
                          "scene": 1, "annotations": anns})
            for t in range(T):
                sub = sum(1 for c in cuts if t >= c)
                counts = [int(torch.randint(1 if v == 0 else 0, m + 1, (1,), generator=g))
                          for v, m in enumerate(max_dets)]
                f = torch.rand(sum(counts), feature_dim, generator=g)
                for v, n in enumerate(counts):
                    for j in range(n):
                        w = int(torch.randint(4, 120, (1,), generator=g)) // (j + 1)
                        x1 = int(torch.randint(0, 300 - w, (1,), generator=g))
                        y1 = int(torch.randint(0, 300 - w, (1,), generator=g))
                        boxes.append([x1, y1, x1 + w - 1, y1 + w - 1])
                        areas.append(w * w - j)
                        cls.append(int(torch.randint(1, n_classes, (1,), generator=g)))
                feats.append(f)
                last = t == T - 1
                action = 12 if last else int(f[0].argmax()) % 12
                st["view_counts"].append(counts)
                st["action"].append(action)
                other = int(torch.randint(0, 12, (1,), generator=g))
                st["executed"].append(other if executed and not last and t % 3 == 1 else action)
                st["object"].append(int(torch.randint(0, counts[0], (1,), generator=g)) if 5 <= action < 12 else -1)
                st["nav"].append(int(torch.randint(0, sum(counts), (1,), generator=g)) if action < 5 else -1)
                st["recp"].append(int(torch.randint(-1, sum(counts), (1,), generator=g)))
                st["instr"].append(n_sub if last else sub)
                st["instr_end"].append(0 if last else int(sum(1 for c in cuts if t + 1 >= c) > sub or t == T - 2))
                st["yaw"].append(float(90 * int(torch.randint(0, 4, (1,), generator=g))))
                st["hor"].append(float(15 * int(torch.randint(-2, 5, (1,), generator=g))))
                step_dets.append(step_dets[-1] + sum(counts))
            traj_steps.append(traj_steps[-1] + T)
        t = {"traj_steps": torch.tensor(traj_steps, dtype=torch.int32),
             "step_dets": torch.tensor(step_dets, dtype=torch.int32),
             "step_view_counts": torch.tensor(st["view_counts"], dtype=torch.uint8),
             "step_action": torch.tensor(st["action"], dtype=torch.uint8),
             "step_object": torch.tensor(st["object"], dtype=torch.int16),
             "step_nav_object": torch.tensor(st["nav"], dtype=torch.int16),
             "step_receptacle": torch.tensor(st["recp"], dtype=torch.int16),
             "step_instr": torch.tensor(st["instr"], dtype=torch.int16),
             "step_instr_end": torch.tensor(st["instr_end"], dtype=torch.uint8),
             "step_agent_yaw_deg": torch.tensor(st["yaw"], dtype=torch.float32),
             "step_horizon_deg": torch.tensor(st["hor"], dtype=torch.float32),
             "det_features": torch.cat(feats).half(),
             "det_box": torch.tensor(boxes, dtype=torch.int16).reshape(-1, 4),
             "det_area": torch.tensor(areas, dtype=torch.int32),
             "det_class": torch.tensor(cls, dtype=torch.uint8)}
        if executed:
            t["step_executed_action"] = torch.tensor(st["executed"], dtype=torch.uint8)
        name = f"shard-{k:05d}.safetensors"
        safetensors_io.save(t, os.path.join(out, name),
                            metadata={"format": "embert-datagen-1", "trajectories": json.dumps(trajs)})
        shards.append({"file": name, "index": k, "trajectories": len(trajs), "steps": traj_steps[-1],
                       "detections": step_dets[-1], "dropped": 0})
    manifest = {"format": "embert-datagen-1", "split": "train", "source": "generated",
                "feature_dim": feature_dim, "image_width": 300, "image_height": 300,
                "view_yaw_offsets_deg": [0, 90, 180, 270], "max_detections_per_view": list(max_dets),
                "actions": list(ALFRED_ACTIONS), "classes": classes, "shard_size": shard_size,
                "total_trajectories_selected": n_traj, "shards": shards, "dropped": []}
    with open(os.path.join(out, "manifest.json"), "w") as f:
        json.dump(manifest, f)
    return manifest
