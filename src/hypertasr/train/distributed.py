"""Data-parallel training under torchrun: the process group, each rank's share of a step's batch,
and gradients averaged by ``DistributedDataParallel``.

``train.world_size = N > 1`` makes the train stage relaunch itself through ``torchrun --standalone
--nproc_per_node N`` (``torchrun_command``).  Every rank builds the same policy from the same seed,
draws the same global batch of the step (``hypertasr.train.loop``: same order, same augmentation
generator) and keeps its contiguous slice of ``batch_size / N`` samples (``shard``).  DDP averages
the gradients, so for a policy whose loss is a mean over independent samples a step equals the
single-process step on the whole batch up to summation order.  Noise a policy draws inside
``compute_loss`` (diffusion timesteps, rendered rays) comes from each rank's own stream
(``global_stream``), so it is independent between ranks but not the single-process draw: such
variants match world size 1 in distribution, not in value.  The reduction order is fixed (gloo on
CPU, NCCL on CUDA), so two runs at one world size are bit-identical.  Rank 0 alone writes
checkpoints and outputs; every rank resumes from the same checkpoint.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import Tensor, nn

from hypertasr.devices import module_device

TORCHRUN_ENV = ("RANK", "LOCAL_RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT")
"""What torchrun sets in every process it starts."""


@dataclass(frozen=True)
class DistContext:
    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def enabled(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


SINGLE = DistContext()
"""The one process of a run at world size 1."""


def launched_by_torchrun() -> bool:
    return all(k in os.environ for k in TORCHRUN_ENV)


def torchrun_command(world_size: int, argv: Sequence[str]) -> list[str]:
    """The command that reruns ``argv`` (a script and its arguments) on ``world_size`` local processes.

    ``--`` ends torchrun's own options: without it, torchrun's parser reads the train stage's
    ``--run`` as an ambiguous abbreviation of its ``--run-path`` and exits 2."""
    return [sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={world_size}",
            "--", *argv]


def init_process_group(world_size: int, device: torch.device) -> DistContext:
    """Join torchrun's process group (gloo on CPU, NCCL on CUDA); ``SINGLE`` at world size 1."""
    if world_size == 1:
        return SINGLE
    if not launched_by_torchrun():
        raise RuntimeError(f"train.world_size={world_size} needs {world_size} processes: run it through "
                           f"`torchrun --standalone --nproc_per_node {world_size}` (the train stage does)")
    env_ws = int(os.environ["WORLD_SIZE"])
    if env_ws != world_size:
        raise RuntimeError(f"train.world_size={world_size}, but torchrun started {env_ws} processes")
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
    return DistContext(rank=dist.get_rank(), world_size=env_ws, local_rank=int(os.environ["LOCAL_RANK"]))


GLOO_DRAIN_S = 0.5
"""How long ``destroy`` releases the GIL after leaving a gloo group (see there)."""


def destroy(ctx: DistContext) -> None:
    """Leave the process group.  On gloo, then release the GIL for ``GLOO_DRAIN_S``: a gloo worker
    thread frees a finished collective's work object only after it has woken the caller, and that
    frees tensors whose Python wrappers need the GIL.  If the interpreter is finalising by then, the
    thread cannot take the GIL, is unwound through a noexcept destructor, and the rank aborts with
    "terminate called without an active exception" after its work is done (a core dump of the DDP
    test's rank 1 showed exactly this, about 1 launch in 140; pytorch/pytorch#179291).  No barrier
    here: on an error path the other ranks may never reach it."""
    if not (ctx.enabled and dist.is_initialized()):
        return
    gloo = dist.get_backend() == "gloo"
    dist.destroy_process_group()
    if gloo:
        time.sleep(GLOO_DRAIN_S)


def barrier(ctx: DistContext) -> None:
    if ctx.enabled:
        dist.barrier()


def global_stream(ctx: DistContext) -> str:
    """The seeding stream of a rank's global RNGs: rank 0 (and world size 1) keep ``global``."""
    return "global" if ctx.rank == 0 else f"global-rank{ctx.rank}"


def shard(batch: dict[str, Any], ctx: DistContext, batch_size: int) -> dict[str, Any]:
    """This rank's contiguous slice of a step's global batch (every per-sample entry: tensors and
    lists whose first dimension is ``batch_size``)."""
    if not ctx.enabled:
        return batch
    n = batch_size // ctx.world_size
    lo, hi = ctx.rank * n, (ctx.rank + 1) * n
    out = {}
    for k, v in batch.items():
        per_sample = (isinstance(v, Tensor) and v.dim() > 0 and v.shape[0] == batch_size) or (
            isinstance(v, (list, tuple)) and len(v) == batch_size)
        out[k] = v[lo:hi] if per_sample else v
    return out


def mean_over_ranks(values: dict[str, float], ctx: DistContext) -> dict[str, float]:
    """Each logged scalar averaged over the ranks (in float64, one all-reduce; same keys everywhere)."""
    if not ctx.enabled:
        return values
    keys = sorted(values)
    t = torch.tensor([values[k] for k in keys], dtype=torch.float64)
    dist.all_reduce(t)
    return {k: float(v) / ctx.world_size for k, v in zip(keys, t.tolist(), strict=True)}


class LossModule(nn.Module):
    """``forward(batch) = policy.compute_loss(batch)``: what DDP wraps, so its hooks see the loss."""

    def __init__(self, policy: nn.Module) -> None:
        super().__init__()
        self.policy = policy

    def forward(self, batch: dict[str, Any]) -> dict[str, Tensor]:
        return self.policy.compute_loss(batch)


def data_parallel(policy: nn.Module, ctx: DistContext) -> nn.Module:
    """The policy's loss wrapped in DDP.  Parameters a variant does not use in a step (a head of
    another task) get no gradient on any rank (``find_unused_parameters``); buffers are constants."""
    device = module_device(policy)
    return nn.parallel.DistributedDataParallel(
        LossModule(policy), device_ids=[device.index] if device.type == "cuda" else None,
        find_unused_parameters=True, broadcast_buffers=False)
