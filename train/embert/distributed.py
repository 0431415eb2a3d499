"""Training across processes: the process group that torchrun describes, the data sharding and
the reductions the trainer needs (docs/training.md, "Training across processes").

Under torchrun (WORLD_SIZE > 1 in the environment) each process is one rank of a
DistributedDataParallel run: gloo on the CPU, NCCL on CUDA. A rank trains on its share of every
global batch (the global batch's examples rank, rank + world, ...), so the global batch is
--batch x world and the schedule, the clipping and the losses are those of one process with that
batch. Without torchrun (or WORLD_SIZE 1) there is no process group: World.single().
"""
import datetime
import os

import torch
import torch.distributed as dist

# rank 0 validates and exports while the others wait at a barrier: allow it that long
TIMEOUT = datetime.timedelta(hours=2)


class World:
    """This process's place in the run: rank, world size, the rank on its node, the device it
    trains on. main: this rank logs, validates and writes the outputs."""

    def __init__(self, rank, size, local_rank, device):
        self.rank, self.size, self.local_rank, self.device = rank, size, local_rank, device
        self.main = rank == 0

    @staticmethod
    def single(device):
        return World(0, 1, 0, device)

    def shard(self, idx):
        """This rank's examples of a global batch: every size-th from its rank. The global batch
        is sorted by length (data.Dataset.batches), so the ranks get alike lengths."""
        return idx[self.rank::self.size]

    def sum(self, values):
        """The sums over the ranks of a list of numbers (the list itself with one process)."""
        if self.size == 1:
            return list(values)
        t = torch.tensor(values, dtype=torch.float64, device=self.device)
        dist.all_reduce(t)
        return t.tolist()

    def barrier(self):
        if self.size > 1:
            dist.barrier()

    def gather(self, obj):
        """Every rank's obj, in rank order (a list of one with one process)."""
        if self.size == 1:
            return [obj]
        out = [None] * self.size
        dist.all_gather_object(out, obj)
        return out


def from_environment(device):
    """The World of this process. With torchrun's WORLD_SIZE > 1, joins the process group (gloo
    for the CPU, NCCL for CUDA, where each rank takes the GPU of its LOCAL_RANK); else
    World.single(device)."""
    size = int(os.environ.get("WORLD_SIZE", "1"))
    if size <= 1:
        return World.single(device)
    rank, local_rank = int(os.environ["RANK"]), int(os.environ.get("LOCAL_RANK", "0"))
    if device.type == "cuda":
        if local_rank >= torch.cuda.device_count():
            raise SystemExit(f"LOCAL_RANK {local_rank}: this node has {torch.cuda.device_count()} "
                             "GPUs; start at most that many processes per node (--nproc_per_node)")
        device = torch.device("cuda", local_rank)
        torch.cuda.set_device(device)
    if not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo", timeout=TIMEOUT)
    if dist.get_world_size() != size:
        raise SystemExit(f"WORLD_SIZE {size} but the process group has {dist.get_world_size()} ranks")
    return World(rank, size, local_rank, device)


def wrap(module, world):
    """module as DistributedDataParallel when there are several ranks (gradients averaged over
    them in backward; parameters broadcast from rank 0 here), else module itself."""
    if world.size == 1:
        return module
    ids = [world.device.index] if world.device.type == "cuda" else None
    # every step reaches every trained parameter (a term without targets is an empty sum in the
    # graph, a rank without a segment sums zeros), so no search for unused ones
    return torch.nn.parallel.DistributedDataParallel(module, device_ids=ids, broadcast_buffers=False)



def leave():
    """Leaves the process group, if this process joined one."""
    if dist.is_initialized():
        dist.destroy_process_group()
