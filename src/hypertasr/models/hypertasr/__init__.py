"""HyperTASR: a shape-preserving UNet whose encoder weights are generated per
sample by an optimisation-biased hypernetwork from (tau, psi_t)."""

from hypertasr.models.hypertasr.adapter import HyperTASRAdapter
from hypertasr.models.hypertasr.condition import CONDITION_KEYS, ConditionEncoder
from hypertasr.models.hypertasr.hypernet import OptimisationHypernet
from hypertasr.models.hypertasr.unet import ParamSpec, UNetLayout, unet_forward

__all__ = [
    "CONDITION_KEYS",
    "ConditionEncoder",
    "HyperTASRAdapter",
    "OptimisationHypernet",
    "ParamSpec",
    "UNetLayout",
    "unet_forward",
]
