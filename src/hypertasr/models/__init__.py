"""Model library: the two policy paradigms, HyperTASR, and the variant registry.

Entry points: ``get_variant(name)``, ``ModelConfig``, ``build_policy(spec, cfg, backbone)``.
"""

from hypertasr.models.builder import build_awareness, build_policy
from hypertasr.models.config import ModelConfig, ModelConfigError
from hypertasr.models.policy import FrozenBackbone, Policy, count_parameters
from hypertasr.models.variants import VARIANTS, VariantSpec, get_variant, variant_names

__all__ = [
    "VARIANTS",
    "FrozenBackbone",
    "ModelConfig",
    "ModelConfigError",
    "Policy",
    "VariantSpec",
    "build_awareness",
    "build_policy",
    "count_parameters",
    "get_variant",
    "variant_names",
]
