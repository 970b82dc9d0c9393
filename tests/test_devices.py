"""The device setting: auto | cpu | cuda, resolved on this machine (tested on the CPU)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
import yaml

from hypertasr import devices
from hypertasr.config import ParamsError, from_dict
from hypertasr.config.params import Params
from hypertasr.devices import describe, resolve_device, to_device
from hypertasr.profiles import resolve_profile

ROOT = Path(__file__).resolve().parents[1]


def test_cpu_is_cpu_and_auto_is_cpu_without_a_gpu(monkeypatch):
    monkeypatch.setattr(devices, "cuda_available", lambda: False)
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto") == torch.device("cpu")
    assert describe(resolve_device("auto")) == "cpu"


def test_auto_and_cuda_pick_the_gpu_of_the_local_rank(monkeypatch):
    monkeypatch.setattr(devices, "cuda_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)
    assert resolve_device("auto") == torch.device("cuda", 0)
    assert resolve_device("cuda", local_rank=1) == torch.device("cuda", 1)
    assert resolve_device("cpu", local_rank=1) == torch.device("cpu")
    with pytest.raises(ParamsError, match=r"'device'.*GPU 2.*only 2"):
        resolve_device("cuda", local_rank=2)


def test_cuda_without_a_gpu_is_an_error_naming_the_key(monkeypatch):
    monkeypatch.setattr(devices, "cuda_available", lambda: False)
    with pytest.raises(ParamsError, match=r"params key 'device': 'cuda' requested.*no CUDA GPU"):
        resolve_device("cuda")
    with pytest.raises(ParamsError, match=r"params key 'device': unknown device 'tpu'"):
        resolve_device("tpu")


def test_params_reject_an_unknown_device_before_any_work():
    data = resolve_profile("toy", ROOT)
    assert from_dict(Params, data).device == "auto"
    with pytest.raises(ParamsError, match=r"params key 'device'.*'gpu'"):
        from_dict(Params, {**data, "device": "gpu"})


def test_to_device_moves_tensors_only():
    batch = {"x": torch.ones(2), "names": ["a", "b"], "n": 3}
    out = to_device(batch, torch.device("cpu"))
    assert out["names"] is batch["names"] and out["n"] == 3 and torch.equal(out["x"], batch["x"])


def test_every_torch_stage_tracks_the_device():
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    for name in ("progress_encoder", "backbone", "train", "offline", "eval", "saliency"):
        body = stages[name].get("do", stages[name])
        assert "device" in body["params"], name
    for name in ("demos", "keyposes", "oracle", "report"):  # no torch model runs there
        body = stages[name].get("do", stages[name])
        assert "device" not in body.get("params", []), name
