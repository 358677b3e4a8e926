"""Data-parallel training across processes under `torchrun` (gloo on CPU, NCCL on CUDA).

Each rank runs the same model on its own batches; before every optimiser step the gradients are averaged over
ranks with one all-reduce per optimiser (`average_gradients`), and the initial weights are broadcast from rank 0,
so the replicas stay identical. This is what DistributedDataParallel does; it is done by hand because a GAN step
calls each discriminator several times with its gradients switched on and off, which DDP's reducer does not
allow without `find_unused_parameters` and static-graph workarounds.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass
class Context:
    rank: int = 0
    world: int = 1
    device: torch.device = torch.device("cpu")

    @property
    def main(self) -> bool:
        return self.rank == 0


def setup(device: str = "auto") -> Context:
    """A context from torchrun's environment (RANK, WORLD_SIZE, LOCAL_RANK), or a single process."""
    use_cuda = torch.cuda.is_available() if device == "auto" else device.startswith("cuda")
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return Context(0, 1, torch.device("cuda" if use_cuda else "cpu") if device == "auto" else torch.device(device))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    if not dist.is_initialized():
        dist.init_process_group("nccl" if use_cuda else "gloo")
    dev = torch.device(f"cuda:{local}") if use_cuda else torch.device("cpu")
    if use_cuda:
        torch.cuda.set_device(dev)
    return Context(dist.get_rank(), dist.get_world_size(), dev)


def broadcast_parameters(module: torch.nn.Module) -> None:
    for t in list(module.parameters()) + list(module.buffers()):
        dist.broadcast(t.data, src=0)


def average_gradients(params: list[torch.nn.Parameter]) -> None:
    """All-reduce the gradients of `params` (one flat buffer) and divide by the world size."""
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    flat = torch.cat([g.reshape(-1) for g in grads])
    dist.all_reduce(flat)
    flat /= dist.get_world_size()
    offset = 0
    for g in grads:
        g.copy_(flat[offset:offset + g.numel()].view_as(g))
        offset += g.numel()


def barrier() -> None:
    if dist.is_initialized():
        dist.barrier()


def shutdown() -> None:
    if dist.is_initialized():
        dist.destroy_process_group()
