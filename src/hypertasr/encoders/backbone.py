"""Frozen 2D feature backbone for the point-cloud paradigm (stands in for CLIP ResNet-50).

3D Diffuser Actor lifts frozen CLIP RN50 feature maps (stride 4-8) to 3D
tokens.  No pretrained weights can be downloaded here, so the pipeline
pretrains a small ResNet-style CNN on keyframe images and freezes it.

Objective: masked autoencoding (a CNN variant of MAE).  Square patches of the
input are replaced by grey and the network reconstructs the hidden pixels from
the visible context through a light per-cell decoder (conv, 1x1 conv, pixel
shuffle).  Why this and not SimSiam/BYOL:

- the features are used densely, one token per feature-map cell, so the
  objective should be dense too; a per-cell linear pixel decoder forces each
  cell to describe its own neighbourhood;
- it keeps colour: the tasks are conditioned on colour words ("the red cube"),
  and contrastive/siamese methods rely on colour jitter that teaches the
  features to ignore colour;
- it cannot collapse, needs no negatives, momentum encoder or large batch,
  which suits a few thousand keyframes on a 2-core CPU;
- its only randomness is the mask, drawn from the loop's per-step generator,
  so pretraining is deterministic and resumable.

GroupNorm instead of BatchNorm keeps train and eval mode the same function.
``load_torchvision_resnet`` adapts real torchvision ResNet weights from a local
file to the same interface (layer1 for stride 4, layer2 for stride 8).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hypertasr.config.encoders import NORMALISATION, BackboneConfig, TorchvisionBackboneConfig
from hypertasr.encoders.store import (
    FrozenMixin,
    load_encoder,
    read_encoder_config,
    register_encoder,
)
from hypertasr.io.weights import read_weights


def _gn(c: int) -> nn.GroupNorm:
    return nn.GroupNorm(math.gcd(8, c), c)


class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.norm1 = _gn(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.norm2 = _gn(cout)
        self.short = (nn.Identity() if stride == 1 and cin == cout
                      else nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), _gn(cout)))

    def forward(self, x: Tensor) -> Tensor:
        h = F.relu(self.norm1(self.conv1(x)))
        return F.relu(self.norm2(self.conv2(h)) + self.short(x))


def _stage(cin: int, cout: int, blocks: int) -> nn.Sequential:
    return nn.Sequential(BasicBlock(cin, cout, 2), *[BasicBlock(cout, cout, 1) for _ in range(blocks - 1)])


@register_encoder("resnet_backbone")
class ResNetBackbone(FrozenMixin, nn.Module):
    """rgb (B, 3, H, W) in [0, 1] -> features (B, out_channels, H / stride, W / stride)."""

    config_cls = BackboneConfig

    def __init__(self, config: BackboneConfig) -> None:
        super().__init__()
        self.config = config
        w = config.width
        self.stem = nn.Sequential(nn.Conv2d(3, w, 3, 2, 1, bias=False), _gn(w), nn.ReLU())
        self.layer1 = _stage(w, w, config.blocks)
        self.layer2 = _stage(w, 2 * w, config.blocks) if config.stride == 8 else nn.Identity()
        self.stride = config.stride
        self.out_channels = 2 * w if config.stride == 8 else w

    def forward(self, rgb: Tensor) -> Tensor:
        # Fixed affine normalisation to roughly zero mean and unit spread.
        return self.layer2(self.layer1(self.stem((rgb - 0.5) / 0.25)))


class MaskedAutoencoder(nn.Module):
    """Pretraining wrapper: backbone + per-cell pixel decoder, loss on hidden pixels only."""

    def __init__(self, backbone: ResNetBackbone) -> None:
        super().__init__()
        self.backbone = backbone
        c, s = backbone.out_channels, backbone.stride
        self.decoder = nn.Sequential(
            nn.Conv2d(c, c, 3, 1, 1), _gn(c), nn.ReLU(), nn.Conv2d(c, 3 * s * s, 1), nn.PixelShuffle(s))

    def compute_loss(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """``batch["rgb"]`` (B, 3, H, W), ``batch["mask"]`` (B, 1, H, W), 1 = hidden."""
        rgb, mask = batch["rgb"], batch["mask"]
        pred = self.decoder(self.backbone(rgb * (1 - mask) + 0.5 * mask))
        err = (pred - rgb).square() * mask
        masked = err.sum() / (3 * mask.sum()).clamp(min=1)
        return {"total": masked, "masked_mse": masked}


class RandomCrop:
    """Augmentation: a random ``size`` x ``size`` window of each image of ``batch["rgb"]``, then
    ``then`` (for example :class:`PatchMask`) on the windows."""

    def __init__(self, size: int, then: Callable[[dict[str, Tensor], torch.Generator], dict[str, Tensor]] | None
                 = None) -> None:
        if size <= 0:
            raise ValueError(f"crop size must be positive, got {size}")
        self.size, self.then = size, then

    def __call__(self, batch: dict[str, Tensor], generator: torch.Generator) -> dict[str, Tensor]:
        rgb, s = batch["rgb"], self.size
        b, _, h, w = rgb.shape
        if s > h or s > w:
            raise ValueError(f"crop size {s} exceeds the images' {h}x{w}")
        ys = torch.randint(0, h - s + 1, (b,), generator=generator).tolist()
        xs = torch.randint(0, w - s + 1, (b,), generator=generator).tolist()
        out = {**batch, "rgb": torch.stack([rgb[i, :, y:y + s, x:x + s] for i, (y, x) in enumerate(zip(ys, xs, strict=True))])}
        return out if self.then is None else self.then(out, generator)


class PatchMask:
    """Augmentation: add ``batch["mask"]``, hiding ``ratio`` of ``patch x patch`` squares per image."""

    def __init__(self, ratio: float, patch: int) -> None:
        self.ratio, self.patch = ratio, patch

    def __call__(self, batch: dict[str, Tensor], generator: torch.Generator) -> dict[str, Tensor]:
        rgb = batch["rgb"]
        b, _, h, w = rgb.shape
        gh, gw = -(-h // self.patch), -(-w // self.patch)
        n_hide = max(1, round(self.ratio * gh * gw))
        rank = torch.rand(b, gh * gw, generator=generator).argsort(dim=1).argsort(dim=1)
        cells = (rank < n_hide).float().view(b, 1, gh, gw)
        mask = cells.repeat_interleave(self.patch, 2).repeat_interleave(self.patch, 3)[:, :, :h, :w]
        return {**batch, "mask": mask.contiguous()}


@register_encoder("torchvision_resnet")
class TorchvisionBackbone(FrozenMixin, nn.Module):
    """A torchvision ResNet cut after layer1 (stride 4) or layer2 (stride 8), same interface as ResNetBackbone."""

    config_cls = TorchvisionBackboneConfig

    def __init__(self, config: TorchvisionBackboneConfig) -> None:
        super().__init__()
        try:  # an optional dependency, only for real torchvision weights
            import torchvision
        except ImportError as e:
            raise ImportError("TorchvisionBackbone needs the 'torchvision' package, which is not installed") from e
        self.config = config
        net = getattr(torchvision.models, config.arch)(weights=None)
        self.stem = nn.Sequential(net.conv1, net.bn1, net.relu, net.maxpool)
        self.layer1 = net.layer1
        self.layer2 = net.layer2 if config.stride == 8 else nn.Identity()
        self.stride = config.stride
        last = (self.layer2 if config.stride == 8 else self.layer1)[-1]
        self.out_channels = (last.conv3 if hasattr(last, "conv3") else last.conv2).out_channels
        mean, std = NORMALISATION[config.normalize]
        self.register_buffer("mean", torch.tensor(mean).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(std).view(1, 3, 1, 1), persistent=False)

    def forward(self, rgb: Tensor) -> Tensor:
        return self.layer2(self.layer1(self.stem((rgb - self.mean) / self.std)))


def load_torchvision_resnet(path: str | Path, arch: str = "resnet50", stride: int = 8,
                            normalize: str = "imagenet") -> TorchvisionBackbone:
    """Frozen torchvision ResNet features from a LOCAL state-dict file (.pth/.pt or .safetensors).

    The file is a full ``torchvision.models.<arch>`` state dict (fc included);
    layers after the cut are ignored.  Raises ImportError without torchvision.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no weights file at {path}")
    model = TorchvisionBackbone(TorchvisionBackboneConfig(arch=arch, stride=stride, normalize=normalize))
    if path.suffix == ".safetensors":
        state = read_weights(path)
    else:
        state = torch.load(path, map_location="cpu", weights_only=True)
    keep = {k: v for k, v in state.items() if k.split(".")[0] in ("conv1", "bn1", "layer1", "layer2")}
    rename = {"conv1": "stem.0", "bn1": "stem.1"}
    mapped = {}
    for k, v in keep.items():
        head, rest = k.split(".", 1)
        if head == "layer2" and stride == 4:
            continue
        mapped[f"{rename.get(head, head)}.{rest}"] = v
    model.load_state_dict(mapped, strict=True)
    return model.freeze()


def load_backbone(path: str | Path) -> nn.Module:
    """A frozen backbone from a local folder written by ``save_encoder``."""
    kind = read_encoder_config(path).get("kind")
    if kind not in ("resnet_backbone", "torchvision_resnet"):
        raise ValueError(f"{path}: expected a backbone encoder, found kind {kind!r}")
    return load_encoder(path)
