"""HyperTASR adapter: z*_t = g_omega(f(z_t; theta(tau, psi_t))), shape-preserving."""

from __future__ import annotations

from collections.abc import Mapping

from torch import Tensor, nn

from hypertasr.models.hypertasr.condition import ConditionEncoder
from hypertasr.models.hypertasr.hypernet import OptimisationHypernet
from hypertasr.models.hypertasr.unet import (
    LowRankWeight,
    UNetLayout,
    Weight,
    init_unet_params,
    unet_forward,
)

__all__ = ["HyperTASRAdapter"]


def _proj(dim: int, cin: int, cout: int) -> nn.Module:
    if cin == cout:
        return nn.Identity()
    return (nn.Conv2d if dim == 2 else nn.Conv3d)(cin, cout, kernel_size=1)


class HyperTASRAdapter(nn.Module):
    """(B, C, *S) -> (B, C, *S), S of ``dim`` axes, each >= 9.

    The optional 1x1 projections (paper A.1: "optional encoders and decoders")
    exist exactly when ``width != channels``; they are ordinary shared layers,
    not generated, since their job is only to size the UNet.  The encoder's
    weights theta are generated per sample from the condition; the decoder's
    omega is shared unless ``generate_decoder`` (the "theta and omega" ablation),
    in which case ``omega`` is the hypernet's starting point omega_0.
    """

    def __init__(
        self,
        channels: int,
        dim: int,
        width: int,
        condition: ConditionEncoder,
        generate_decoder: bool = False,
        steps: int = 8,
        rank: int = 8,
        hidden: int = 64,
        step_init: float = 0.05,
    ) -> None:
        super().__init__()
        self.layout = UNetLayout(dim, width)
        self.generate_decoder = generate_decoder
        self.in_proj = _proj(dim, channels, width)
        self.out_proj = _proj(dim, width, channels)
        self.theta0 = init_unet_params(self.layout.encoder_specs())
        self.omega = init_unet_params(self.layout.decoder_specs())
        self.condition = condition
        specs = self.layout.encoder_specs()
        if generate_decoder:
            specs += self.layout.decoder_specs()
        self.hypernet = OptimisationHypernet(
            specs, condition.dim, steps=steps, rank=rank, emb_dim=hidden,
            hidden=hidden, step_init=step_init,
        )

    def static_params(self) -> dict[str, Tensor]:
        """theta_0 and omega (omega_0), shared by the batch."""
        return {**self.theta0, **self.omega}

    def generate(self, batch: Mapping[str, Tensor], materialize: bool = False) -> dict[str, Weight]:
        """Per-sample generated weights for the condition in ``batch``: factored
        (:class:`LowRankWeight`) or, with ``materialize``, plain (B, *shape) tensors."""
        out = self.hypernet(self.condition(batch), self.static_params())
        if materialize:
            out = {k: v.materialize() if isinstance(v, LowRankWeight) else v for k, v in out.items()}
        return out

    def forward(
        self, x: Tensor, batch: Mapping[str, Tensor] | None = None, zero_updates: bool = False
    ) -> Tensor:
        """``zero_updates`` skips the hypernet: the static UNet with theta_0 (and omega)."""
        params: dict[str, Weight] = self.static_params()
        if not zero_updates:
            if batch is None:
                raise ValueError("HyperTASRAdapter needs the batch (its condition inputs)")
            params.update(self.generate(batch))
        return self.out_proj(unet_forward(self.in_proj(x), params, self.layout))
