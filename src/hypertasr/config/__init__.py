"""Typed, validated params: the schema engine, every section, and the root :class:`Params`.

``load_params`` reads ``params.yaml`` (or any profile), rejects unknown keys and
out-of-range values with an error that names the offending key, and returns a
:class:`Params`.  It runs before any simulator or model is built, so a bad file
never touches existing outputs.  This package is a leaf: models, train,
encoders and every stage import it, never the reverse.
"""

from hypertasr.config.encoders import BackboneConfig, TorchvisionBackboneConfig, VAEConfig
from hypertasr.config.model import ModelConfig
from hypertasr.config.params import Params, load_params
from hypertasr.config.schema import ParamsError, check, checker, from_dict, read_yaml, to_dict
from hypertasr.config.sections import (
    EPISODE_SEED_LIMIT,
    EPISODES_PER_SEED,
    SEEDS_LIMIT,
    DemoParams,
    EvalParams,
    KeyposeParams,
    LanguageParams,
    OfflineParams,
    ReportParams,
    RunSpec,
    TrainRuns,
    ValParams,
    max_episode_seed,
)
from hypertasr.config.train import TrainConfig

__all__ = [
    "EPISODES_PER_SEED", "EPISODE_SEED_LIMIT", "SEEDS_LIMIT", "BackboneConfig", "DemoParams", "EvalParams",
    "KeyposeParams", "LanguageParams", "ModelConfig", "OfflineParams", "Params", "ParamsError", "ReportParams", "RunSpec",
    "TorchvisionBackboneConfig", "TrainConfig", "TrainRuns", "VAEConfig", "ValParams", "check", "checker", "from_dict",
    "load_params", "max_episode_seed", "read_yaml", "to_dict",
]
