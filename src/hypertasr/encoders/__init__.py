"""Frozen encoders: MiniLM language features (tau), the progress VAE (psi), the 2D backbone.

Heavy dependencies (transformers) load lazily, inside the language module.
"""

from hypertasr.encoders.backbone import (
    BackboneConfig,
    ResNetBackbone,
    load_backbone,
    load_torchvision_resnet,
    train_backbone,
)
from hypertasr.encoders.io import freeze, load_encoder, save_encoder
from hypertasr.encoders.vae import (
    ProgressVAE,
    VAEConfig,
    load_autoencoder_kl,
    load_progress_encoder,
    train_vae,
)

__all__ = [
    "BackboneConfig", "ProgressVAE", "ResNetBackbone", "VAEConfig", "freeze", "load_autoencoder_kl",
    "load_backbone", "load_encoder", "load_progress_encoder", "load_torchvision_resnet", "save_encoder",
    "train_backbone", "train_vae",
]
