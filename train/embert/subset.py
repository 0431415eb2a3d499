"""A datagen directory made of some shards of another, as symlinks and a manifest listing only
them (the trainer reads it like any datagen output):

    python3 -m embert.subset SRC DST --shards 2,6     # these shard indices
    python3 -m embert.subset SRC DST --every 3        # indices 1, 4, 7, ... (k % 3 == 1 % 3)
"""
import argparse
import json
import os

from .data import read_manifest


def make_subset(src, dst, keep):
    """Writes DST/manifest.json with the shards of SRC whose index `keep` accepts, each a symlink
    to SRC's file. Returns the kept manifest entries."""
    m = read_manifest(src)
    m["shards"] = [s for s in m["shards"] if keep(int(s["index"]))]
    if not m["shards"]:
        raise SystemExit(f"{src}: no shard is selected")
    kept = {int(s["index"]) for s in m["shards"]}
    m["dropped"] = [d for d in m.get("dropped", []) if d.get("shard") in kept]
    os.makedirs(dst, exist_ok=True)
    for s in m["shards"]:
        link = os.path.join(dst, s["file"])
        if not os.path.lexists(link):
            os.symlink(os.path.abspath(os.path.join(src, s["file"])), link)
    with open(os.path.join(dst, "manifest.json"), "w") as f:
        json.dump(m, f, indent=1)
    return m["shards"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("src")
    p.add_argument("dst")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--shards", help="comma-separated shard indices")
    g.add_argument("--every", type=int, help="every E-th shard, from index 1 % E")
    a = p.parse_args()
    if a.shards is not None:
        want = {int(x) for x in a.shards.split(",") if x.strip()}
        keep = want.__contains__
    else:
        if a.every < 1:
            raise SystemExit(f"--every is {a.every}; it must be >= 1")
        keep = lambda k: k % a.every == 1 % a.every  # noqa: E731
    shards = make_subset(a.src, a.dst, keep)
    print(f"subset: {len(shards)} shards, {sum(s['trajectories'] for s in shards)} trajectories, "
          f"{sum(s['steps'] for s in shards)} steps -> {a.dst}")


if __name__ == "__main__":
    main()
