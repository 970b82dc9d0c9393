"""The frozen encoders' sections: ``progress_encoder`` (the VAE of psi_t) and ``backbone``.

Each nests its pretraining run's settings as ``train`` (a :class:`TrainConfig`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hypertasr.config.schema import checker
from hypertasr.config.train import TrainConfig


def _default_vae_train() -> TrainConfig:
    return TrainConfig(steps=2000, batch_size=32, optimizer="adam", lr=1e-3, checkpoint_every=500, log_every=50)


@dataclass(frozen=True)
class VAEConfig:
    image_size: int = 64
    """Images are resized (bilinear, antialiased) to this square size before encoding."""
    latent_dim: int = 64
    """P, the size of psi_t."""
    channels: tuple[int, ...] = (32, 64, 128, 128)
    """Widths of the stride-2 conv stages; image_size must be divisible by 2**len(channels)."""
    kl_weight: float = 0.1
    """beta: weight of the per-pixel KL term against the per-pixel MSE."""
    train: TrainConfig = field(default_factory=_default_vae_train)
    """Optimiser settings for the pretraining run."""

    def validate(self, key: str = "progress_encoder") -> None:
        _check = checker(key)
        _check(len(self.channels) >= 1 and all(isinstance(c, int) and c > 0 for c in self.channels),
               "channels", f"must be a non-empty list of positive integers, got {self.channels!r}")
        _check(isinstance(self.image_size, int) and 8 <= self.image_size <= 1024, "image_size",
               f"must be an integer in [8, 1024], got {self.image_size!r}")
        _check(self.image_size % (2 ** len(self.channels)) == 0, "image_size",
               f"must be divisible by 2**len(channels) = {2 ** len(self.channels)}, got {self.image_size}")
        _check(isinstance(self.latent_dim, int) and 1 <= self.latent_dim <= 4096, "latent_dim",
               f"must be an integer in [1, 4096], got {self.latent_dim!r}")
        _check(self.kl_weight >= 0, "kl_weight", f"must be >= 0, got {self.kl_weight}")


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
    crop: int = 0
    """Pretraining sees a random ``crop`` x ``crop`` window of each image (0: the whole image), at
    the cost of pretraining at that size; the frozen backbone then runs on whole images, as a
    convolutional network can."""
    train: TrainConfig = field(default_factory=_default_backbone_train)
    """Optimiser settings for the pretraining run."""

    def validate(self, key: str = "backbone") -> None:
        _check = checker(key)
        _check(isinstance(self.width, int) and 4 <= self.width <= 1024, "width",
               f"must be an integer in [4, 1024], got {self.width!r}")
        _check(self.stride in (4, 8), "stride", f"must be 4 or 8, got {self.stride!r}")
        _check(isinstance(self.blocks, int) and 1 <= self.blocks <= 8, "blocks",
               f"must be an integer in [1, 8], got {self.blocks!r}")
        _check(0 < self.mask_ratio < 1, "mask_ratio", f"must be in (0, 1), got {self.mask_ratio}")
        _check(isinstance(self.mask_patch, int) and 1 <= self.mask_patch <= 128, "mask_patch",
               f"must be an integer in [1, 128], got {self.mask_patch!r}")
        _check(isinstance(self.crop, int) and self.crop >= 0, "crop", f"must be an integer >= 0, got {self.crop!r}")
        _check(self.crop % self.mask_patch == 0 and self.crop % self.stride == 0, "crop",
               f"must be a multiple of mask_patch ({self.mask_patch}) and stride ({self.stride}), got {self.crop}")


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

    def validate(self, key: str = "torchvision_resnet") -> None:
        _check = checker(key)
        _check(self.arch in ("resnet18", "resnet34", "resnet50", "resnet101", "resnet152"), "arch",
               f"unsupported torchvision arch '{self.arch}'")
        _check(self.stride in (4, 8), "stride", f"must be 4 or 8, got {self.stride!r}")
        _check(self.normalize in NORMALISATION, "normalize",
               f"unknown normalisation '{self.normalize}'; known: {', '.join(NORMALISATION)}")
