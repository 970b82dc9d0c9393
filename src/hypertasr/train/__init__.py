"""Training: config, optimisers, the one generic loop, canonical fingerprints."""

from hypertasr.train.config import TrainConfig
from hypertasr.train.fingerprint import fingerprint, param_counts
from hypertasr.train.loop import TrainResult, load_trained, train, update_step
from hypertasr.train.optim import Lamb, build_optimizer, build_scheduler

__all__ = [
    "Lamb", "TrainConfig", "TrainResult", "build_optimizer", "build_scheduler", "fingerprint",
    "load_trained", "param_counts", "train", "update_step",
]
