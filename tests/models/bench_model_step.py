"""Seconds per training step and parameter count of every registered variant.

Run: .venv/bin/python tests/models/bench_model_step.py [--threads 2] [--batch 8] [--repeats 5]

Times one optimiser step (forward, backward, Adam) at the default ModelConfig
on a synthetic batch, with the pipeline's frozen ResNetBackbone (64 channels,
stride 8; ``--backbone tiny`` for a 3-conv stand-in).  Reports the minimum wall time over interleaved rounds
(the least disturbed by other processes) and the minimum process CPU time, then
each variant's wall time over its paradigm's baseline.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import torch
from model_testkit import TinyBackbone, synthetic_batch
from torch import nn

from hypertasr.config import ModelConfig
from hypertasr.models.builder import build_policy
from hypertasr.models.policy import count_parameters
from hypertasr.models.variants import get_variant, variant_names

BASELINE = {"voxel": "gnfactor", "pointcloud": "3dda"}


def make_backbone(kind: str) -> nn.Module:
    if kind == "resnet":
        # the pipeline's frozen backbone (randomly initialised: same cost as pretrained)
        from hypertasr.encoders.backbone import BackboneConfig, ResNetBackbone

        return ResNetBackbone(BackboneConfig())
    return TinyBackbone(64, 8)


def make_step(name: str, cfg: ModelConfig, batch: dict, backbone: str
              ) -> tuple[Callable[[], None], int]:
    """One optimiser step (forward, backward, Adam) of a fresh policy, and its
    trainable parameter count."""
    torch.manual_seed(0)
    policy = build_policy(get_variant(name), cfg, make_backbone(backbone))
    policy.train()
    opt = torch.optim.Adam([p for p in policy.parameters() if p.requires_grad], lr=1e-4)

    def step() -> None:
        loss = policy.compute_loss(batch)["total"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    return step, count_parameters(policy, trainable_only=True)


def time_all(names: list[str], cfg: ModelConfig, batch: dict, repeats: int, backbone: str
             ) -> dict[str, tuple[float, float, int]]:
    """Interleaved rounds (one step of every variant per round), so a burst of
    load from other processes hits all variants alike; the minimum over rounds
    is the least disturbed estimate."""
    steps = {n: make_step(n, cfg, batch, backbone) for n in names}
    for step, _ in steps.values():
        step()  # warm-up: allocator, oneDNN primitive caches
    walls: dict[str, list[float]] = {n: [] for n in names}
    cpus: dict[str, list[float]] = {n: [] for n in names}
    for _ in range(repeats):
        for n, (step, _) in steps.items():
            w0, c0 = time.perf_counter(), time.process_time()
            step()
            walls[n].append(time.perf_counter() - w0)
            cpus[n].append(time.process_time() - c0)
    return {n: (min(walls[n]), min(cpus[n]), steps[n][1]) for n in names}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--variants", nargs="*", default=None)
    ap.add_argument("--backbone", choices=["resnet", "tiny"], default="resnet",
                    help="resnet: the pipeline's ResNetBackbone (64 ch, stride 8); "
                         "tiny: TinyBackbone(64, 8)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = ModelConfig()
    batch = synthetic_batch(cfg, args.batch)
    names = args.variants or variant_names()
    rows = time_all(names, cfg, batch, args.repeats, args.backbone)
    print(f"threads={args.threads} batch={args.batch} image={cfg.image_size} V={cfg.voxel_size} "
          f"backbone={args.backbone}")
    print("| variant | s/step (wall) | s/step (CPU) | trainable params | wall / baseline |")
    print("|---|---|---|---|---|")
    for n, (wall, cpu, params) in rows.items():
        base = BASELINE[get_variant(n).paradigm]
        ratio = f"{wall / rows[base][0]:.2f}" if base in rows and base != n else "-"
        print(f"| {n} | {wall:.3f} | {cpu:.3f} | {params / 1e6:.2f}M | {ratio} |")


if __name__ == "__main__":
    main()
