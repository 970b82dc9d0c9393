"""Attention maps: the gradient of the scene representation with respect to the input image.

For a keypose sample, ``|d ||z*||^2 / d rgb|`` summed over the colour channels, where ``z*`` is
``Policy.representation(batch)``: z*_t after HyperTASR, z_t for a baseline.  The squared norm
weighs every representation element by its own magnitude, so the map shows which pixels the
representation the policy acts on is most sensitive to (paper Figure 3).  psi_t enters as the
frozen progress encoder's cached latent, so gradients flow through the scene path only.
Each sample is its own batch of one, so no batch statistics couple the maps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from hypertasr.devices import module_device, to_device
from hypertasr.io.jsonfile import read_json


def episode_samples(keyposes_root: str | Path, task: str, episode: int) -> np.ndarray:
    """Indices (within ``task``) of ``episode``'s keypose samples, in keypose order."""
    folder = Path(keyposes_root) / task
    eps = np.load(folder / "episode.npy")
    idx = np.nonzero(eps == episode)[0]
    if idx.size == 0:
        raise ValueError(f"{folder}: no samples of episode {episode} (episodes: {sorted(set(eps.tolist()))})")
    order = np.argsort(np.load(folder / "keypose_index.npy")[idx], kind="stable")
    return idx[order]


def saliency_map(policy: torch.nn.Module, batch: dict[str, torch.Tensor]) -> np.ndarray:
    """|d ||representation||^2 / d rgb| summed over channels for a batch of one.  -> (H, W) float32"""
    batch = to_device(batch, module_device(policy))
    rgb = batch["rgb"].detach().clone().requires_grad_(True)
    z = policy.representation({**batch, "rgb": rgb})
    (grad,) = torch.autograd.grad(z.float().pow(2).sum(), rgb)
    return grad.abs().sum(1)[0].cpu().numpy().astype(np.float32)


def compute_saliency(policy: torch.nn.Module, dataset, task: str, episode: int, keyposes_root: str | Path,
                     out_path: str | Path) -> Path:
    """Maps for every keypose of one episode; writes ``out_path`` (npz: rgb (K, H, W, 3) uint8,
    saliency (K, H, W) float32, keypose_index (K,), instruction, task)."""
    policy.eval()
    local = episode_samples(keyposes_root, task, episode)
    first = dataset.task_range(task).start
    rgbs, maps = [], []
    for i in local:
        batch = dataset.get_batch([first + int(i)])
        maps.append(saliency_map(policy, batch))
        rgbs.append((batch["rgb"][0].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8))
    meta = read_json(Path(keyposes_root) / task / "meta.json")
    instruction = next(e["instruction"] for e in meta["episodes"] if e["episode"] == episode)
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    kp = np.load(Path(keyposes_root) / task / "keypose_index.npy")[local]
    # np.savez writes zip entries with a fixed timestamp, so the bytes depend on the arrays only
    np.savez(out_path, rgb=np.stack(rgbs), saliency=np.stack(maps), keypose_index=kp.astype(np.int64),
             instruction=np.array(instruction), task=np.array(task))
    return out_path
