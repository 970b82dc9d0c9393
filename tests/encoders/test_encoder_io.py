import pytest
import torch
from torch import nn

from hypertasr.encoders.store import ENCODERS, freeze, load_encoder, save_encoder


def test_registry_lists_kinds():
    import hypertasr.encoders  # noqa: F401

    assert {"vae", "resnet_backbone", "torchvision_resnet"} <= set(ENCODERS)


def test_save_rejects_unregistered_modules(tmp_path):
    with pytest.raises(TypeError, match="not a registered encoder"):
        save_encoder(nn.Linear(2, 2), tmp_path)


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_encoder(tmp_path)
    (tmp_path / "config.json").write_text('{"kind": "clip"}')
    with pytest.raises(ValueError, match="unknown encoder kind 'clip'"):
        load_encoder(tmp_path)


def test_freeze_plain_module():
    m = freeze(nn.Sequential(nn.Linear(2, 2), nn.Dropout(0.5)))
    assert not m.training and all(not p.requires_grad for p in m.parameters())
    x = torch.ones(1, 2, requires_grad=True)
    m(x).sum().backward()
    assert x.grad is not None
