"""Where torch runs: the ``device`` param (``auto | cpu | cuda``) resolved on this machine.

Training, the evaluation policy, the offline metric and the saliency maps all take their device
from here.  The device changes the bytes (kernels differ), so params track ``device`` and every
stage writes the device it actually used (``describe``) into its outputs' config: a run resolved
from ``auto`` on a GPU machine never passes for a CPU run.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch

from hypertasr.config.schema import ParamsError

DEVICE_CHOICES = ("auto", "cpu", "cuda")


def cuda_available() -> bool:
    """torch can use a CUDA GPU (a CUDA build and a visible device)."""
    return torch.cuda.is_available()


def resolve_device(name: str, local_rank: int = 0) -> torch.device:
    """The torch device of the ``device`` param: ``cpu``; ``cuda`` (``cuda:<local_rank>``, the GPU of
    this data-parallel process); ``auto``: cuda when available, else cpu.  ``cuda`` without a usable
    GPU is an error naming the param, before any work starts."""
    if name not in DEVICE_CHOICES:
        raise ParamsError(f"params key 'device': unknown device '{name}'; known: {', '.join(DEVICE_CHOICES)}")
    if name == "cpu" or (name == "auto" and not cuda_available()):
        return torch.device("cpu")
    if not cuda_available():
        build = torch.version.cuda or "a CPU-only build"
        raise ParamsError(f"params key 'device': 'cuda' requested, but torch {torch.__version__} ({build}) "
                          "sees no CUDA GPU; use device: auto or cpu, or `make setup TORCH=cuda` on a GPU machine")
    if local_rank >= torch.cuda.device_count():
        raise ParamsError(f"params key 'device': process {local_rank} needs GPU {local_rank}, but only "
                          f"{torch.cuda.device_count()} are visible (train.world_size > GPUs?)")
    return torch.device("cuda", local_rank)


def describe(device: torch.device) -> str:
    """What an output's config records: ``cpu``, or ``cuda (<GPU name>, CUDA <version>)``."""
    if device.type != "cuda":
        return device.type
    return f"cuda ({torch.cuda.get_device_name(device)}, CUDA {torch.version.cuda})"


def to_device(batch: Mapping[str, Any], device: torch.device) -> dict[str, Any]:
    """``batch`` with every tensor on ``device`` (other entries as they are); a no-op copy of the
    mapping when they are there already."""
    return {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


def module_device(module: torch.nn.Module) -> torch.device:
    """The device of a module's first parameter (or buffer); cpu for one that has neither."""
    first = next(iter(module.parameters()), None)
    if first is None:
        first = next(iter(module.buffers()), None)
    return first.device if first is not None else torch.device("cpu")
