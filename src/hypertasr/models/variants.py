"""The one registry of model variants (design.md, "Variants").

A variant is a frozen :class:`VariantSpec`; the builder composes modules from
its fields and never looks at its name.  Inconsistent combinations fail when
the spec is constructed.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["VariantSpec", "VARIANTS", "get_variant", "variant_names", "register_variant"]

PARADIGMS = ("voxel", "pointcloud")
AWARENESS = ("none", "hypernet", "cross_attention")
CONDITIONS = ("tau", "psi")


@dataclass(frozen=True)
class VariantSpec:
    name: str
    """Registry key, also the DVC matrix value (``train@<name>-<seed>``)."""
    paradigm: str
    """``voxel`` (GNFactor-style, learned volume) or ``pointcloud`` (3DDA-style, frozen backbone)."""
    awareness: str
    """``none``, ``hypernet`` (HyperTASR) or ``cross_attention`` (task awareness by transformer)."""
    condition: tuple[str, ...]
    """Inputs of the task awareness: any of ``tau`` (instruction), ``psi`` (progress)."""
    generate_decoder: bool = False
    """HyperTASR also generates the decoder omega (the "theta and omega" ablation)."""
    distillation: bool = False
    """GNFactor's feature-distillation renderer (voxel only)."""
    paper_row: str = ""
    """Row label of the paper's tables this variant reproduces."""

    @property
    def uses_backbone(self) -> bool:
        """Whether the policy reads the frozen 2D backbone's features: the point-cloud paradigm's
        scene tokens, the voxel paradigm's distillation targets."""
        return self.paradigm == "pointcloud" or self.distillation

    def __post_init__(self) -> None:
        def fail(msg: str) -> None:
            raise ValueError(f"variant '{self.name}': {msg}")

        if self.paradigm not in PARADIGMS:
            fail(f"paradigm must be one of {PARADIGMS}, got {self.paradigm!r}")
        if self.awareness not in AWARENESS:
            fail(f"awareness must be one of {AWARENESS}, got {self.awareness!r}")
        if not isinstance(self.condition, tuple):
            fail(f"condition must be a tuple, got {type(self.condition).__name__}")
        bad = [c for c in self.condition if c not in CONDITIONS]
        if bad:
            fail(f"condition has unknown inputs {bad}; known: {CONDITIONS}")
        if len(set(self.condition)) != len(self.condition):
            fail(f"condition lists an input twice: {self.condition}")
        if self.awareness == "none" and self.condition:
            fail("awareness 'none' takes no condition")
        if self.awareness != "none" and not self.condition:
            fail(f"awareness '{self.awareness}' needs a non-empty condition")
        if self.generate_decoder and self.awareness != "hypernet":
            fail("generate_decoder needs awareness 'hypernet'")
        if self.distillation and self.paradigm != "voxel":
            fail("distillation exists only for the voxel paradigm")
        if self.awareness == "cross_attention" and self.paradigm != "pointcloud":
            fail("cross_attention awareness exists only for the pointcloud paradigm")


VARIANTS: dict[str, VariantSpec] = {}


def register_variant(spec: VariantSpec) -> VariantSpec:
    if spec.name in VARIANTS:
        raise ValueError(f"variant '{spec.name}' registered twice")
    VARIANTS[spec.name] = spec
    return spec


_TP = ("tau", "psi")
for _spec in (
    VariantSpec("gnfactor", "voxel", "none", (), distillation=True, paper_row="GNFactor"),
    VariantSpec("gnfactor_hypertasr", "voxel", "hypernet", _TP,
                paper_row="GNFactor w/ HyperTASR"),
    VariantSpec("gnfactor_hypertasr_distill", "voxel", "hypernet", _TP, distillation=True,
                paper_row="HyperTASR w/ Feature Distillation"),
    VariantSpec("gnfactor_hypertasr_tau", "voxel", "hypernet", ("tau",),
                paper_row="HyperTASR conditioned on tau"),
    VariantSpec("gnfactor_hypertasr_theta_omega", "voxel", "hypernet", _TP,
                generate_decoder=True, paper_row="HyperTASR predicting theta and omega"),
    VariantSpec("3dda", "pointcloud", "none", (), paper_row="3D Diffuser Actor"),
    VariantSpec("3dda_transformer", "pointcloud", "cross_attention", _TP,
                paper_row="Task-Awareness by Transformer"),
    VariantSpec("3dda_hypertasr", "pointcloud", "hypernet", _TP, paper_row="3D DA w/ HyperTASR"),
    VariantSpec("3dda_hypertasr_tau", "pointcloud", "hypernet", ("tau",),
                paper_row="HyperTASR conditioned on tau (3DDA, Table 10)"),
    VariantSpec("3dda_hypertasr_theta_omega", "pointcloud", "hypernet", _TP,
                generate_decoder=True,
                paper_row="HyperTASR predicting theta and omega (3DDA, Table 10)"),
):
    register_variant(_spec)


def variant_names() -> list[str]:
    return list(VARIANTS)


def get_variant(name: str) -> VariantSpec:
    """The registered spec; an unknown name raises KeyError listing the known ones."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise KeyError(f"unknown variant '{name}'; known: {', '.join(VARIANTS)}") from None
