"""The one training loop: every policy variant and every encoder pretraining runs through it.

Contract with the model: ``policy.compute_loss(batch) -> dict`` with a scalar
``"total"`` (other scalar entries are logged as loss components).  Contract
with the data: ``len(dataset)`` and either ``dataset.get_batch(indices)`` or
``dataset[i] -> dict`` (stacked here).

Determinism and resume
----------------------
Nothing random is carried from step to step.  Before step ``s`` the loop
reseeds torch's, numpy's and Python's global RNGs from ``(seed, s)``, so a
policy may draw noise with ``torch.randn`` (diffusion timesteps, dropout).
The batch at step ``s`` is a slice of epoch-wise permutations seeded from
``(seed, epoch)``, and augmentation gets its own ``torch.Generator`` seeded
from ``(seed, s)``.  A checkpoint therefore only has to hold the model,
optimiser, scheduler, step and logged history (RNG states are saved too), and
a run killed at any point and rerun ends bit-identical to an uninterrupted
one.  Checkpoints are written to a temporary file and renamed, so a kill
during a write leaves the previous checkpoint intact.

Outputs in ``out_dir``
----------------------
``model.safetensors`` (final weights), ``fingerprint.txt`` (tensor
fingerprint of those weights), ``metrics.json`` (deterministic: parameter
counts, final losses, fingerprint), ``timing.json`` (wall-clock; excluded
from hash checks), ``train_config.json`` (the resolved config and seed) and
``live/`` (dvclive curves without timestamps, rewritten at every checkpoint
and at the end).  ``timing.json`` covers the steps run by the last call that
ran any (``steps_timed``, ``resumed_from``).  Resumable checkpoints live in
``ckpt_dir`` (default ``out_dir/checkpoints``; only the latest is kept).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn
from tqdm.auto import tqdm

from hypertasr.config.train import TrainConfig
from hypertasr.devices import module_device, to_device
from hypertasr.io.atomic import atomic_write_text
from hypertasr.io.fingerprint import param_counts
from hypertasr.io.jsonfile import dumps_json
from hypertasr.io.weights import save_weights
from hypertasr.seeding import make_generator, seed_globals
from hypertasr.train.checkpoint import (
    CHECKPOINT_FORMAT,
    checkpoint_path,
    latest_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from hypertasr.train.distributed import (
    SINGLE,
    DistContext,
    barrier,
    data_parallel,
    global_stream,
    mean_over_ranks,
    shard,
)
from hypertasr.train.live import write_live
from hypertasr.train.optim import build_optimizer, build_scheduler
from hypertasr.train.sampling import batch_order

log = logging.getLogger(__name__)

Batch = dict[str, Any]
Augment = Callable[[Batch, torch.Generator], Batch]


def collate(dataset: Any, indices: Tensor) -> Batch:
    """Batch of ``indices``: ``dataset.get_batch`` if it has one, else stack ``dataset[i]``."""
    if hasattr(dataset, "get_batch"):
        return dataset.get_batch(indices)
    items = [dataset[int(i)] for i in indices]
    out: Batch = {}
    for key in items[0]:
        vals = [it[key] for it in items]
        if isinstance(vals[0], Tensor):
            out[key] = torch.stack(vals)
        elif isinstance(vals[0], np.ndarray):
            out[key] = torch.from_numpy(np.stack(vals))
        elif isinstance(vals[0], (bool, int, float)):
            out[key] = torch.tensor(vals)
        else:
            out[key] = vals
    return out


# --------------------------------------------------------------------------- one step
def update_step(policy: nn.Module, optimizer: torch.optim.Optimizer, batch: Batch,
                grad_clip: float = 0.0, loss_fn: Callable[[Batch], dict] | None = None) -> dict[str, float]:
    """One gradient step: loss, backward, clip, optimiser step.

    ``loss_fn`` (default ``policy.compute_loss``) is the data-parallel wrapper under DDP, whose
    backward averages the gradients over the ranks before the clip.
    Returns every scalar entry of ``policy.compute_loss(batch)`` as a float, plus
    ``grad_norm`` (the global L2 norm before clipping).  Raises FloatingPointError
    on a non-finite total loss, so a diverged run fails instead of writing NaNs.
    """
    optimizer.zero_grad(set_to_none=True)
    losses = (loss_fn or policy.compute_loss)(batch)
    if "total" not in losses:
        raise KeyError(f"{type(policy).__name__}.compute_loss must return a 'total' entry; got {sorted(losses)}")
    total = losses["total"]
    if not torch.isfinite(total).all():
        raise FloatingPointError(f"non-finite total loss {total.item()}")
    total.backward()
    params = [p for g in optimizer.param_groups for p in g["params"] if p.grad is not None]
    max_norm = grad_clip if grad_clip > 0 else float("inf")
    grad_norm = torch.nn.utils.clip_grad_norm_(params, max_norm, foreach=False) if params else torch.zeros(())
    optimizer.step()
    out = {}
    for k, v in losses.items():
        if isinstance(v, Tensor) and v.numel() == 1:
            out[k] = float(v.detach().item())
        elif isinstance(v, (int, float)):
            out[k] = float(v)
    out["grad_norm"] = float(grad_norm)
    return out


# --------------------------------------------------------------------------- the loop
@dataclass(frozen=True)
class TrainResult:
    out_dir: Path
    step: int
    """Steps completed when train() returned."""
    finished: bool
    """False when stopped early by ``stop_at`` (no final outputs written)."""
    resumed_from: int
    """Step of the checkpoint this call resumed from (0 for a fresh start)."""
    fingerprint: str | None
    final_losses: dict[str, float]


def train(
    policy: nn.Module,
    dataset: Any,
    cfg: TrainConfig,
    out_dir: str | Path,
    seed: int,
    *,
    ckpt_dir: str | Path | None = None,
    augment: Augment | None = None,
    stop_at: int | None = None,
    progress: bool = True,
    desc: str = "train",
    dist: DistContext = SINGLE,
) -> TrainResult:
    """Train ``policy`` on ``dataset`` for ``cfg.steps`` steps, resuming from ``ckpt_dir`` if possible.

    ``augment(batch, generator) -> batch`` runs on each batch with a generator
    seeded from ``(seed, step)``.  ``stop_at`` stops after that many steps with a
    checkpoint but no final outputs (what an interrupted run leaves behind).  ``dist`` is this
    process's place in a data-parallel run (``hypertasr.train.distributed``): every rank calls
    ``train`` alike, rank 0 alone writes files.
    """
    if dist.world_size != cfg.world_size:
        raise ValueError(f"train.world_size={cfg.world_size}, but this process is one of {dist.world_size}")
    cfg.validate("train")
    out_dir = Path(out_dir)
    ckpt_dir = Path(ckpt_dir) if ckpt_dir is not None else out_dir / "checkpoints"
    if dist.is_main:
        out_dir.mkdir(parents=True, exist_ok=True)
        ckpt_dir.mkdir(parents=True, exist_ok=True)
    barrier(dist)
    # The loop reseeds global RNGs every step; the caller gets its own states back afterwards,
    # as well as its thread count and determinism setting.
    prev_threads, prev_det = torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()
    prev_np, prev_py = np.random.get_state(), random.getstate()
    torch.set_num_threads(cfg.num_threads)
    # cuBLAS needs this for deterministic matmuls; it only takes effect if set before the
    # first CUDA matmul of the process (stages should also put it in their command).
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.use_deterministic_algorithms(True)
    try:
        with torch.random.fork_rng(devices=[]):
            return _train(policy, dataset, cfg, out_dir, ckpt_dir, seed, augment, stop_at,
                          progress and dist.is_main, desc, dist)
    finally:
        torch.set_num_threads(prev_threads)
        torch.use_deterministic_algorithms(prev_det)
        np.random.set_state(prev_np)
        random.setstate(prev_py)


def _train(policy, dataset, cfg, out_dir, ckpt_dir, seed, augment, stop_at, progress, desc, dist) -> TrainResult:
    cfg_dict = dataclasses.asdict(cfg)
    trainable = [p for p in policy.parameters() if p.requires_grad]
    optimizer = build_optimizer(trainable, cfg)
    scheduler = build_scheduler(optimizer, cfg)
    order = batch_order(dataset, cfg, seed)
    device = module_device(policy)
    loss_fn = data_parallel(policy, dist) if dist.enabled else None

    step, history, window, window_n = 0, [], {}, 0
    ckpt = latest_checkpoint(ckpt_dir)
    if ckpt is not None:
        state = torch.load(ckpt, map_location="cpu", weights_only=True)
        if (state.get("format") != CHECKPOINT_FORMAT or state.get("config") != cfg_dict
                or state.get("seed") != seed or state.get("dataset_len") != len(dataset)):
            log.warning("%s was written by a different config, seed or dataset; starting from scratch", ckpt)
        else:
            policy.load_state_dict(state["model"])
            optimizer.load_state_dict(state["optimizer"])
            scheduler.load_state_dict(state["scheduler"])
            set_rng_state(state["rng"])
            step, history = int(state["step"]), list(state["history"])
            window, window_n = dict(state["window"]), int(state["window_n"])
            log.info("resumed from %s (step %d)", ckpt, step)
    resumed_from = step
    end = cfg.steps if stop_at is None else min(cfg.steps, stop_at)

    def checkpoint() -> None:
        if not dist.is_main:
            barrier(dist)
            return
        path = checkpoint_path(ckpt_dir, step)
        save_checkpoint(path, {
            "format": CHECKPOINT_FORMAT, "step": step, "seed": seed, "config": cfg_dict, "dataset_len": len(dataset),
            "model": policy.state_dict(), "optimizer": optimizer.state_dict(),
            "scheduler": scheduler.state_dict(), "rng": rng_state(),
            "history": history, "window": window, "window_n": window_n,
        })
        for old in ckpt_dir.glob("step_*.pt"):
            if old != path:
                old.unlink()
        write_live(out_dir / "live", history)  # curves so far, for watching a long run
        barrier(dist)

    policy.train()
    t_loop, t_update, n_timed = time.perf_counter(), 0.0, 0
    bar = tqdm(total=cfg.steps, initial=step, desc=desc, disable=not progress, dynamic_ncols=True)
    while step < end:
        seed_globals(seed, step, global_stream(dist))
        batch = collate(dataset, order.indices(step))
        if augment is not None:
            batch = augment(batch, make_generator(seed, step, "augment"))
        # Every rank draws and augments the whole batch, then keeps its slice: the samples of a
        # step are those of world size 1.
        batch = to_device(shard(batch, dist, cfg.batch_size), device)
        lr = optimizer.param_groups[0]["lr"]
        t0 = time.perf_counter()
        losses = mean_over_ranks(update_step(policy, optimizer, batch, cfg.grad_clip, loss_fn), dist)
        t_update += time.perf_counter() - t0
        n_timed += 1
        scheduler.step()
        step += 1
        losses["lr"] = lr
        for k, v in losses.items():
            window[k] = window.get(k, 0.0) + v
        window_n += 1
        if step % cfg.log_every == 0 or step == cfg.steps:
            row = {"step": step, **{k: v / window_n for k, v in sorted(window.items())}}
            history.append(row)
            window, window_n = {}, 0
            bar.set_postfix(loss=f"{row['total']:.4g}")
            if dist.is_main:
                log.info("step %d: %s", step, {k: round(v, 6) for k, v in row.items() if k != "step"})
        if step % cfg.checkpoint_every == 0 or step == end:
            checkpoint()
        bar.update(1)
    bar.close()
    wall = time.perf_counter() - t_loop
    optimizer.zero_grad(set_to_none=True)  # do not hand back stale gradients

    if step < cfg.steps:
        return TrainResult(out_dir, step, False, resumed_from, None, dict(history[-1]) if history else {})
    if not dist.is_main:
        barrier(dist)  # rank 0 writes the outputs
        return TrainResult(out_dir, step, True, resumed_from, None, {k: v for k, v in history[-1].items() if k != "step"})

    fp = save_weights(policy, out_dir / "model.safetensors")
    atomic_write_text(out_dir / "fingerprint.txt", fp + "\n")
    write_live(out_dir / "live", history)
    total, n_trainable = param_counts(policy)
    final = {k: v for k, v in history[-1].items() if k != "step"}
    atomic_write_text(out_dir / "metrics.json", dumps_json({
        "steps": cfg.steps, "seed": seed, "param_count": total, "trainable_param_count": n_trainable,
        "final_loss": final["total"], "final_losses": final, "fingerprint": fp,
    }))
    if n_timed or not (out_dir / "timing.json").is_file():  # a no-op rerun keeps the real timing
        atomic_write_text(out_dir / "timing.json", dumps_json({
            "steps_timed": n_timed, "resumed_from": resumed_from, "num_threads": cfg.num_threads,
            "wall_s": wall, "s_per_1k_steps": 1000 * wall / n_timed if n_timed else None,
            "update_s_per_1k_steps": 1000 * t_update / n_timed if n_timed else None,
        }))
    atomic_write_text(out_dir / "train_config.json", dumps_json({"seed": seed, "train": cfg_dict}))
    barrier(dist)
    return TrainResult(out_dir, step, True, resumed_from, fp, final)
