"""Small shared building blocks: MLP, attention (optionally with 3D rotary
relative positions), transformer layers, sinusoidal embeddings.

Attention is written out (einsum + softmax) rather than calling a fused kernel:
at these sizes it costs the same on CPU and its forward and backward are
deterministic by construction.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

__all__ = [
    "MLP",
    "Attention",
    "FeedForward",
    "TransformerLayer",
    "rotary_3d",
    "apply_rotary",
    "sinusoidal_embedding",
]

_NEG = -1e9  # finite mask value: a fully masked row gives a uniform, not NaN, softmax


class MLP(nn.Sequential):
    """Linear layers with GELU between them. (..., in_dim) -> (..., out_dim)."""

    def __init__(self, in_dim: int, hidden: int, out_dim: int, layers: int = 2) -> None:
        dims = [in_dim] + [hidden] * (layers - 1) + [out_dim]
        mods: list[nn.Module] = []
        for i in range(layers):
            mods.append(nn.Linear(dims[i], dims[i + 1]))
            if i < layers - 1:
                mods.append(nn.GELU())
        super().__init__(*mods)


def rotary_3d(
    xyz: Tensor, head_dim: int, min_wavelength: float = 0.01, max_wavelength: float = 2.0
) -> tuple[Tensor, Tensor]:
    """Rotary angles for 3D positions, as in 3D Diffuser Actor's relative encoding.

    The head dimension is split into 3 equal parts (x, y, z); each part is a set
    of 2D rotation pairs with geometric wavelengths between ``min_wavelength``
    and ``max_wavelength`` metres, so the dot product of a rotated query and key
    depends only on their offset.

    Args:
        xyz: (B, N, 3) metres.
    Returns:
        cos, sin: (B, N, 3, head_dim // 6).
    """
    if head_dim % 6 != 0:
        raise ValueError(f"rotary 3D needs head_dim divisible by 6, got {head_dim}")
    nf = head_dim // 6
    if nf == 1:
        wl = torch.tensor([max_wavelength], dtype=xyz.dtype, device=xyz.device)
    else:
        t = torch.arange(nf, dtype=xyz.dtype, device=xyz.device) / (nf - 1)
        wl = min_wavelength * (max_wavelength / min_wavelength) ** t
    ang = xyz[..., None] * (2 * math.pi / wl)  # (B, N, 3, nf)
    return ang.cos(), ang.sin()


def apply_rotary(x: Tensor, cos: Tensor, sin: Tensor) -> Tensor:
    """Rotate (B, h, N, head_dim) by angles (B, N, 3, head_dim // 6)."""
    b, h, n, d = x.shape
    nf = d // 6
    x = x.reshape(b, h, n, 3, 2, nf)
    x1, x2 = x[..., 0, :], x[..., 1, :]
    c, s = cos[:, None], sin[:, None]
    out = torch.stack([x1 * c - x2 * s, x1 * s + x2 * c], dim=-2)
    return out.reshape(b, h, n, d)


class Attention(nn.Module):
    """Multi-head attention; optional rotary 3D positions on queries and keys.

    forward(q (B, Nq, D), kv (B, Nk, D), key_mask (B, Nk) bool True = attend,
            q_pos (B, Nq, 3), k_pos (B, Nk, 3)) -> (B, Nq, D)
    """

    def __init__(self, dim: int, heads: int, kv_dim: int | None = None) -> None:
        super().__init__()
        if dim % heads != 0:
            raise ValueError(f"dim {dim} not divisible by heads {heads}")
        self.heads = heads
        self.head_dim = dim // heads
        kv_dim = kv_dim or dim
        self.q = nn.Linear(dim, dim)
        self.kv = nn.Linear(kv_dim, 2 * dim)
        self.out = nn.Linear(dim, dim)

    def forward(
        self,
        q: Tensor,
        kv: Tensor,
        key_mask: Tensor | None = None,
        q_pos: Tensor | None = None,
        k_pos: Tensor | None = None,
    ) -> Tensor:
        b, nq, _ = q.shape
        nk = kv.shape[1]
        h, d = self.heads, self.head_dim
        qh = self.q(q).reshape(b, nq, h, d).transpose(1, 2)
        k, v = self.kv(kv).reshape(b, nk, 2, h, d).permute(2, 0, 3, 1, 4)
        if q_pos is not None and k_pos is not None:
            qh = apply_rotary(qh, *rotary_3d(q_pos, d))
            k = apply_rotary(k, *rotary_3d(k_pos, d))
        scores = torch.einsum("bhqd,bhkd->bhqk", qh, k) / math.sqrt(d)
        if key_mask is not None:
            scores = scores.masked_fill(~key_mask[:, None, None, :], _NEG)
        attn = scores.softmax(dim=-1)
        out = torch.einsum("bhqk,bhkd->bhqd", attn, v).transpose(1, 2).reshape(b, nq, h * d)
        return self.out(out)


class FeedForward(nn.Sequential):
    """Pre-norm MLP block body. (..., D) -> (..., D)."""

    def __init__(self, dim: int, mult: int = 2) -> None:
        super().__init__(nn.LayerNorm(dim), nn.Linear(dim, dim * mult), nn.GELU(),
                         nn.Linear(dim * mult, dim))


class TransformerLayer(nn.Module):
    """Pre-norm attention (self or cross) + feed-forward, both residual.

    forward(x (B, N, D), ctx (B, M, Dc) or None for self-attention, ctx_mask (B, M),
            x_pos (B, N, 3), ctx_pos (B, M, 3)) -> (B, N, D)
    """

    def __init__(
        self, dim: int, heads: int, cross: bool = False, ctx_dim: int | None = None, ff: bool = True
    ) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.ctx_norm = nn.LayerNorm(ctx_dim or dim) if cross else None
        self.attn = Attention(dim, heads, kv_dim=ctx_dim)
        self.ff = FeedForward(dim) if ff else None

    def forward(
        self,
        x: Tensor,
        ctx: Tensor | None = None,
        ctx_mask: Tensor | None = None,
        x_pos: Tensor | None = None,
        ctx_pos: Tensor | None = None,
    ) -> Tensor:
        xn = self.norm(x)
        if ctx is None:
            kv, k_pos = xn, x_pos
        else:
            if self.ctx_norm is None:
                raise ValueError("this layer was built for self-attention; pass ctx=None")
            kv, k_pos = self.ctx_norm(ctx), ctx_pos
        x = x + self.attn(xn, kv, ctx_mask, x_pos, k_pos)
        if self.ff is not None:
            x = x + self.ff(x)
        return x


def sinusoidal_embedding(t: Tensor, dim: int, max_period: float = 10_000.0) -> Tensor:
    """(B,) timesteps -> (B, dim) sin/cos features (DDPM's timestep embedding)."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32,
                                                           device=t.device) / half)
    ang = t.float()[:, None] * freqs[None]
    emb = torch.cat([ang.cos(), ang.sin()], dim=-1)
    return F.pad(emb, (0, dim % 2))
