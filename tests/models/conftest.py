"""Fixtures of the model tests: a tiny config, a tiny backbone, a tiny batch."""

from __future__ import annotations

import pytest
import torch
from model_testkit import TinyBackbone, synthetic_batch

from hypertasr.config import ModelConfig

TINY = dict(
    image_size=48, psi_dim=8, voxel_size=12, voxel_encoder_width=8, voxel_feature_dim=16,
    perceiver_dim=32, perceiver_latents=16, perceiver_layers=1, perceiver_heads=2, head_hidden=32,
    render_rays=16, render_samples=8, render_hidden=16, pc_dim=24, pc_heads=2,
    pc_scene_layers=1, pc_denoise_layers=1, sampling_steps=3, voxel_adapter_width=8,
    pc_adapter_width=8, cond_dim=16, hypernet_rank=4, hypernet_hidden=16,
)


@pytest.fixture(scope="session")
def tiny_cfg() -> ModelConfig:
    return ModelConfig(**TINY)


@pytest.fixture
def tiny_backbone() -> TinyBackbone:
    torch.manual_seed(123)
    return TinyBackbone(out_channels=8, stride=4)


@pytest.fixture
def tiny_batch(tiny_cfg: ModelConfig) -> dict[str, torch.Tensor]:
    return synthetic_batch(tiny_cfg, batch_size=2, seed=7)


@pytest.fixture(autouse=True)
def one_thread():
    """The tensors here are tiny: a second intra-op thread only adds fork/join
    latency, which on a busy 2-core machine can cost seconds per test."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
