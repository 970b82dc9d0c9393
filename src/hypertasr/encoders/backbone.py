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
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hypertasr.config import ParamsError
from hypertasr.encoders.images import ImageDataset
from hypertasr.encoders.io import FrozenMixin, register_encoder
from hypertasr.train.config import TrainConfig
from hypertasr.train.loop import seeded, train

SECTION = "backbone"


def _check(cond: bool, key: str, msg: str) -> None:
    if not cond:
        raise ParamsError(f"params key '{SECTION}.{key}': {msg}")


def _gn(c: int) -> nn.GroupNorm:
    return nn.GroupNorm(math.gcd(8, c), c)


def _default_backbone_train() -> TrainConfig:
    return TrainConfig(steps=2000, batch_size=32, optimizer="adamw", lr=1e-3, weight_decay=0.05,
                       schedule="cosine", warmup=100, checkpoint_every=500, log_every=50)


@dataclass(frozen=True)
class BackboneConfig:
    width: int = 32
    """Channels after the stem and in stage 1; stage 2 (stride 8) doubles it."""
    stride: int = 8
    """Output stride, 4 or 8."""
    blocks: int = 2
    """Residual blocks per stage."""
    mask_ratio: float = 0.5
    """Fraction of patches hidden during pretraining."""
    mask_patch: int = 8
    """Side of a hidden square patch, in pixels."""
    train: TrainConfig = field(default_factory=_default_backbone_train)
    """Optimiser settings for the pretraining run."""

    def __post_init__(self) -> None:
        _check(isinstance(self.width, int) and 4 <= self.width <= 1024, "width",
               f"must be an integer in [4, 1024], got {self.width!r}")
        _check(self.stride in (4, 8), "stride", f"must be 4 or 8, got {self.stride!r}")
        _check(isinstance(self.blocks, int) and 1 <= self.blocks <= 8, "blocks",
               f"must be an integer in [1, 8], got {self.blocks!r}")
        _check(0 < self.mask_ratio < 1, "mask_ratio", f"must be in (0, 1), got {self.mask_ratio}")
        _check(isinstance(self.mask_patch, int) and 1 <= self.mask_patch <= 128, "mask_patch",
               f"must be an integer in [1, 128], got {self.mask_patch!r}")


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


def train_backbone(images: np.ndarray, cfg: BackboneConfig, seed: int, out_dir: str | Path | None = None,
                   progress: bool = True) -> ResNetBackbone:
    """Masked-autoencoder pretraining on uint8 images (N, H, W, 3); returns the backbone frozen.

    H and W must be divisible by ``cfg.stride``.
    """
    h, w = np.asarray(images).shape[1:3]
    if h % cfg.stride or w % cfg.stride:
        raise ValueError(f"image size {h}x{w} is not divisible by the backbone stride {cfg.stride}")
    with seeded(seed, "backbone-init"):
        model = MaskedAutoencoder(ResNetBackbone(cfg))
    data, augment = ImageDataset(images), PatchMask(cfg.mask_ratio, cfg.mask_patch)
    if out_dir is None:
        with tempfile.TemporaryDirectory() as tmp:
            train(model, data, cfg.train, tmp, seed, augment=augment, progress=progress, desc="backbone")
    else:
        train(model, data, cfg.train, out_dir, seed, augment=augment, progress=progress, desc="backbone")
    return model.backbone.freeze()


# --------------------------------------------------------------------------- torchvision
NORMALISATION = {
    "imagenet": ((0.485, 0.456, 0.406), (0.229, 0.224, 0.225)),
    "clip": ((0.48145466, 0.4578275, 0.40821073), (0.26862954, 0.26130258, 0.27577711)),
}


@dataclass(frozen=True)
class TorchvisionBackboneConfig:
    arch: str = "resnet50"
    """torchvision.models constructor name (resnet18/34/50/101/152)."""
    stride: int = 8
    """4: layer1 output; 8: layer2 output."""
    normalize: str = "imagenet"
    """Input normalisation statistics: imagenet or clip."""

    def __post_init__(self) -> None:
        _check(self.arch in ("resnet18", "resnet34", "resnet50", "resnet101", "resnet152"), "arch",
               f"unsupported torchvision arch '{self.arch}'")
        _check(self.stride in (4, 8), "stride", f"must be 4 or 8, got {self.stride!r}")
        _check(self.normalize in NORMALISATION, "normalize",
               f"unknown normalisation '{self.normalize}'; known: {', '.join(NORMALISATION)}")


@register_encoder("torchvision_resnet")
class TorchvisionBackbone(FrozenMixin, nn.Module):
    """A torchvision ResNet cut after layer1 (stride 4) or layer2 (stride 8), same interface as ResNetBackbone."""

    config_cls = TorchvisionBackboneConfig

    def __init__(self, config: TorchvisionBackboneConfig) -> None:
        super().__init__()
        try:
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
        from safetensors.torch import load_file

        state = load_file(str(path))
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
    from hypertasr.encoders.io import load_encoder, read_encoder_config

    kind = read_encoder_config(path).get("kind")
    if kind not in ("resnet_backbone", "torchvision_resnet"):
        raise ValueError(f"{path}: expected a backbone encoder, found kind {kind!r}")
    return load_encoder(path)
