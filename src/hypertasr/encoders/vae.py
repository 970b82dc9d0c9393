"""Progress encoder psi: a small convolutional VAE, pretrained on keyframes and frozen.

It stands in for the paper's frozen Stable Diffusion VAE encoder, whose weights
cannot be downloaded here (design, "Deviations").  psi_t is the posterior
mean of the current image, a (B, P) vector.  :func:`load_autoencoder_kl`
loads a real diffusers ``AutoencoderKL`` from a local folder instead, behind
the same ``encode(rgb) -> (B, P)`` interface.
"""

from __future__ import annotations

import math
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hypertasr.config.encoders import VAEConfig
from hypertasr.encoders.store import (
    FrozenMixin,
    freeze,
    load_encoder,
    read_encoder_config,
    register_encoder,
)


def _gn(c: int) -> nn.GroupNorm:
    # GroupNorm, not BatchNorm: no running statistics, so train and eval mode
    # compute the same function and a frozen encoder does not depend on the batch.
    return nn.GroupNorm(math.gcd(8, c), c)


def resize(rgb: Tensor, size: int) -> Tensor:
    """(B, 3, H, W) -> (B, 3, size, size); identity when already that size."""
    if rgb.shape[-2:] == (size, size):
        return rgb
    return F.interpolate(rgb, size=(size, size), mode="bilinear", align_corners=False, antialias=True)


@register_encoder("vae")
class ProgressVAE(FrozenMixin, nn.Module):
    """Conv VAE: rgb (B, 3, H, W) in [0, 1] -> posterior N(mu, sigma^2) over (B, P)."""

    config_cls = VAEConfig

    def __init__(self, config: VAEConfig) -> None:
        super().__init__()
        self.config = config
        ch = config.channels
        self.grid = config.image_size // (2 ** len(ch))
        layers, prev = [], 3
        for c in ch:
            layers += [nn.Conv2d(prev, c, 4, 2, 1), _gn(c), nn.SiLU()]
            prev = c
        self.enc = nn.Sequential(*layers)
        flat = ch[-1] * self.grid * self.grid
        self.to_stats = nn.Linear(flat, 2 * config.latent_dim)
        self.from_latent = nn.Linear(config.latent_dim, flat)
        layers = []
        for c in reversed(ch[:-1]):
            layers += [nn.ConvTranspose2d(prev, c, 4, 2, 1), _gn(c), nn.SiLU()]
            prev = c
        layers += [nn.ConvTranspose2d(prev, 3, 4, 2, 1)]
        self.dec = nn.Sequential(*layers)

    @property
    def latent_dim(self) -> int:
        return self.config.latent_dim

    def posterior(self, rgb: Tensor) -> tuple[Tensor, Tensor]:
        """rgb (B, 3, H, W) in [0, 1] -> (mu, logvar), each (B, P)."""
        h = self.enc(resize(rgb, self.config.image_size) * 2 - 1)
        mu, logvar = self.to_stats(h.flatten(1)).chunk(2, dim=1)
        return mu, logvar.clamp(-30.0, 20.0)

    def encode(self, rgb: Tensor) -> Tensor:
        """psi: the posterior mean (B, P).  Differentiable; wrap in no_grad to precompute."""
        return self.posterior(rgb)[0]

    def decode(self, z: Tensor) -> Tensor:
        """(B, P) -> rgb (B, 3, S, S) in [0, 1], S = config.image_size."""
        c = self.config.channels[-1]
        h = self.from_latent(z).view(-1, c, self.grid, self.grid)
        return torch.sigmoid(self.dec(h))

    def forward(self, rgb: Tensor) -> Tensor:
        return self.encode(rgb)

    def compute_loss(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """beta-VAE loss on ``batch["rgb"]``: per-pixel MSE + kl_weight * KL / (3 S^2)."""
        x = resize(batch["rgb"], self.config.image_size)
        mu, logvar = self.posterior(x)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)  # global RNG: the loop seeds it per step
        recon = F.mse_loss(self.decode(z), x)
        kl = (-0.5 * (1 + logvar - mu.square() - logvar.exp()).sum(dim=1)).mean()
        total = recon + self.config.kl_weight * kl / x[0].numel()
        return {"total": total, "recon": recon, "kl": kl}


# --------------------------------------------------------------------------- diffusers
class AutoencoderKLEncoder(FrozenMixin, nn.Module):
    """A frozen diffusers ``AutoencoderKL`` as psi: rgb (B, 3, H, W) in [0, 1] -> (B, C * pool^2).

    Its latent mean (times the scaling factor) is average-pooled to ``pool x pool``
    and flattened, so P = latent_channels * pool^2 (64 for SD's 4 channels, pool 4).
    """

    def __init__(self, vae: nn.Module, pool: int = 4, image_size: int | None = None) -> None:
        super().__init__()
        self.vae = vae
        self.pool = pool
        self.image_size = image_size
        self.scaling = float(getattr(vae.config, "scaling_factor", 1.0))
        self.latent_dim = int(vae.config.latent_channels) * pool * pool

    def encode(self, rgb: Tensor) -> Tensor:
        x = resize(rgb, self.image_size) if self.image_size else rgb
        latent = self.vae.encode(x * 2 - 1).latent_dist.mean * self.scaling
        return F.adaptive_avg_pool2d(latent, self.pool).flatten(1)

    def forward(self, rgb: Tensor) -> Tensor:
        return self.encode(rgb)


def load_autoencoder_kl(path: str | Path, pool: int = 4, image_size: int | None = None) -> AutoencoderKLEncoder:
    """Load a diffusers AutoencoderKL from a LOCAL folder (config.json + diffusion_pytorch_model.{safetensors,bin}).

    Never touches the network.  Raises ImportError if diffusers is not installed.
    """
    path = Path(path)
    if not (path / "config.json").is_file():
        raise FileNotFoundError(f"{path}: not a diffusers model folder (no config.json)")
    weights = [path / f"diffusion_pytorch_model.{ext}" for ext in ("safetensors", "bin")]
    if not any(w.is_file() for w in weights):
        raise FileNotFoundError(f"{path}: no diffusion_pytorch_model.safetensors or .bin")
    try:  # an optional dependency (the dev extra), only for a real Stable Diffusion VAE
        from diffusers import AutoencoderKL
    except ImportError as e:
        raise ImportError(
            "load_autoencoder_kl needs the 'diffusers' package, which is not installed; "
            "use the project's own VAE (load_progress_encoder on a folder written by save_encoder)"
        ) from e
    vae = AutoencoderKL.from_pretrained(str(path), local_files_only=True)
    return AutoencoderKLEncoder(freeze(vae), pool=pool, image_size=image_size).freeze()


def load_progress_encoder(path: str | Path, **kwargs) -> nn.Module:
    """psi from a local folder: the project's VAE (save_encoder) or a diffusers AutoencoderKL.

    Either way the result is frozen and has ``encode(rgb (B, 3, H, W)) -> (B, P)``.
    """
    meta = read_encoder_config(path)
    if meta.get("_class_name") == "AutoencoderKL":
        return load_autoencoder_kl(path, **kwargs)
    return load_encoder(path, kind="vae")
