"""The HyperTASR shape-preserving UNet, written functionally so its weights can
be either shared tensors or per-sample tensors produced by the hypernetwork.

Structure (paper, Appendix A.1, Fig. 5), for ``d`` = 2 or 3 and width ``w``:

    x (B, w, S)                                        skip s0
    3 x conv block:  conv k3 s2 -> conv k1 -> InstanceNorm -> LeakyReLU
        channels w -> 2w -> 4w -> 8w, size S -> S/2 -> S/4 -> S/8   skips s1, s2
    3 x transposed-conv block: convT k3 s2 -> InstanceNorm -> LeakyReLU, then + skip
        channels 8w -> 4w -> 2w -> w, size back to S (output_padding picks the
        exact size of the skip, so odd sizes round-trip too)
    -> (B, w, S)

Choices the paper leaves open:
- Convolutions carry no bias: every conv here is followed by InstanceNorm,
  which subtracts each channel's mean and so cancels a bias exactly.  The
  per-channel affine (gain, shift) of each InstanceNorm is part of the block's
  parameters instead, so the hypernetwork still controls a per-channel offset.
- Skips are added, not concatenated: the decoder then needs no extra fusion
  convs and keeps ``w`` channels at full size, which the optional 1x1
  projections around the UNet (in ``adapter.py``) map back.
- LeakyReLU slope 0.01 (PyTorch's default).

Parameter tensors are named ``enc{i}_conv3``, ``enc{i}_conv1``, ``enc{i}_gain``,
``enc{i}_shift``, ``dec{j}_convT``, ``dec{j}_gain``, ``dec{j}_shift``.  A tensor
with the layer's own shape is shared by the batch; one with an extra leading
batch dimension is applied per sample with a grouped convolution (batch folded
into the groups), never a Python loop over samples.  The hypernetwork's output,
a :class:`LowRankWeight` (shared theta_0 + per-sample low-rank update), is
applied in factored form, which is what the adapter's forward uses; the tests
check it against the grouped convolution with the materialised weights.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn

__all__ = [
    "MIN_SIZE",
    "ParamSpec",
    "UNetLayout",
    "LowRankWeight",
    "unet_forward",
    "init_unet_params",
]

LEAKY_SLOPE = 0.01
DEPTH = 3
MIN_SIZE = 2**DEPTH + 1
"""Smallest input size per axis: the deepest level must keep more than one
element, which InstanceNorm needs in training (9 -> 5 -> 3 -> 2)."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter tensor of the UNet.

    ``shape`` is the layer's own shape (conv: (out, in, k..); convT: (in, out, k..);
    norm: (C,)).  Matrices are seen as ``(shape[0], prod(shape[1:]))`` by the hypernet.
    """

    name: str
    shape: tuple[int, ...]
    block: str

    @property
    def is_matrix(self) -> bool:
        return len(self.shape) > 1

    @property
    def matrix_shape(self) -> tuple[int, int]:
        return self.shape[0], math.prod(self.shape[1:])


@dataclass(frozen=True)
class UNetLayout:
    """Channel plan of the UNet: ``dim`` 2 or 3, base ``width``."""

    dim: int
    width: int

    def __post_init__(self) -> None:
        if self.dim not in (2, 3):
            raise ValueError(f"UNetLayout.dim must be 2 or 3, got {self.dim}")
        if self.width < 1:
            raise ValueError(f"UNetLayout.width must be >= 1, got {self.width}")

    @property
    def channels(self) -> tuple[int, ...]:
        return tuple(self.width * 2**i for i in range(DEPTH + 1))

    def encoder_specs(self) -> list[ParamSpec]:
        c, k3, k1 = self.channels, (3,) * self.dim, (1,) * self.dim
        specs = []
        for i in range(DEPTH):
            blk = f"enc{i}"
            specs += [
                ParamSpec(f"{blk}_conv3", (c[i + 1], c[i], *k3), blk),
                ParamSpec(f"{blk}_conv1", (c[i + 1], c[i + 1], *k1), blk),
                ParamSpec(f"{blk}_gain", (c[i + 1],), blk),
                ParamSpec(f"{blk}_shift", (c[i + 1],), blk),
            ]
        return specs

    def decoder_specs(self) -> list[ParamSpec]:
        c, k3 = self.channels, (3,) * self.dim
        specs = []
        for j in range(DEPTH):
            blk, cin, cout = f"dec{j}", c[DEPTH - j], c[DEPTH - j - 1]
            specs += [
                ParamSpec(f"{blk}_convT", (cin, cout, *k3), blk),
                ParamSpec(f"{blk}_gain", (cout,), blk),
                ParamSpec(f"{blk}_shift", (cout,), blk),
            ]
        return specs


def init_unet_params(specs: list[ParamSpec]) -> nn.ParameterDict:
    """PyTorch's default conv init for weights; norm gain 1 and shift 0."""
    params = nn.ParameterDict()
    for s in specs:
        if s.is_matrix:
            w = torch.empty(s.shape)
            # kaiming_uniform_(a=sqrt(5)) as nn.ConvNd; its fan-in is shape[1] * k for
            # both conv and convT weights, matching what nn.ConvTransposeNd does.
            nn.init.kaiming_uniform_(w, a=math.sqrt(5))
        elif s.name.endswith("_gain"):
            w = torch.ones(s.shape)
        else:
            w = torch.zeros(s.shape)
        params[s.name] = nn.Parameter(w)
    return params


class LowRankWeight(NamedTuple):
    """A per-sample weight ``W_b = base + left @ core_b @ right.T`` in factored form.

    base: the layer's own shape, shared; left: (rows, p) and right: (cols, p),
    shared bases; core: (B, p, p), per sample; (rows, cols) = (shape[0],
    prod(shape[1:])).  A conv with it is the shared conv with ``base`` and the
    p basis filters ``right`` (one conv op), followed by a per-sample
    ``(rows, p)`` mixing of the basis responses (a batched matmul, i.e. a
    grouped 1x1 conv with the batch folded into the groups).  That is the same
    linear map as convolving with the B materialised weights (``materialize``),
    at a fraction of the cost.
    """

    base: Tensor
    left: Tensor
    core: Tensor
    right: Tensor

    def materialize(self) -> Tensor:
        """(B, *shape)."""
        bsz = self.core.shape[0]
        delta = self.left @ self.core @ self.right.t()  # (B, rows, cols)
        return (self.base.reshape(1, *delta.shape[1:]) + delta).reshape(bsz, *self.base.shape)


Weight = Tensor | LowRankWeight


def _batched(w: Tensor, spec_ndim: int) -> bool:
    return w.dim() == spec_ndim + 1


def _grouped(op: Callable[..., Tensor], x: Tensor, w: Tensor, **kw: object) -> Tensor:
    """Apply ``op`` per sample by folding the batch into the channel groups:
    x (B, Cin, *S), w (B * C0, C1, k..) -> (B, C', *S')."""
    b = x.shape[0]
    y = op(x.reshape(1, -1, *x.shape[2:]), w, groups=b, **kw)
    return y.reshape(b, -1, *y.shape[2:])


_CHANNELS_LAST = {4: torch.channels_last, 5: torch.channels_last_3d}


def _channels_last(x: Tensor) -> bool:
    """Channels innermost in memory (channels_last / channels_last_3d, or a channel
    slice of such a tensor).  A standard contiguous map has stride(1) = prod(S) > 1."""
    return x.stride(1) == 1 and math.prod(x.shape[2:]) > 1


def _channel_mix(mix: Tensor, x: Tensor) -> Tensor:
    """Per-sample 1x1 channel mixing: mix (B, Cout, Cin) applied to x (B, Cin, *S)
    -> (B, Cout, *S), in the memory format of ``x`` and without a layout copy
    (``flatten(2)`` of a channels-last map would copy it)."""
    if _channels_last(x):
        y = x.movedim(1, -1).flatten(1, -2) @ mix.transpose(1, 2)  # (B, N, Cout)
        return y.unflatten(1, x.shape[2:]).movedim(-1, 1)
    return (mix @ x.flatten(2)).reshape(x.shape[0], -1, *x.shape[2:])


def _conv(x: Tensor, w: Weight, dim: int, stride: int, padding: int) -> Tensor:
    """(B, Cin, S) * weight (Cout, Cin, k..), (B, Cout, Cin, k..) or low-rank -> (B, Cout, S')."""
    conv = F.conv2d if dim == 2 else F.conv3d
    if isinstance(w, LowRankWeight) and stride == 1 and all(k == 1 for k in w.base.shape[2:]):
        # a 1x1 conv is a matmul: form the small per-sample (Cout, Cin) weights
        mix = (w.left @ w.core) @ w.right.t()  # (B, Cout, Cin)
        return _channel_mix(w.base.flatten(1) + mix, x)
    if isinstance(w, LowRankWeight):
        cout, cin, p = w.base.shape[0], w.base.shape[1], w.right.shape[1]
        filters = w.right.t().reshape(p, cin, *w.base.shape[2:])
        y = conv(x, torch.cat([w.base, filters]), stride=stride, padding=padding)
        return y[:, :cout] + _channel_mix(w.left @ w.core, y[:, cout:])  # mix (B, Cout, p)
    if not _batched(w, dim + 2):
        return conv(x, w, stride=stride, padding=padding)
    return _grouped(conv, x, w.reshape(-1, *w.shape[2:]), stride=stride, padding=padding)


def _conv_t(x: Tensor, w: Weight, dim: int, out_size: tuple[int, ...]) -> Tensor:
    """k3 s2 p1 transposed conv to exactly ``out_size``.
    (B, Cin, S) * weight (Cin, Cout, k..), (B, Cin, Cout, k..) or low-rank -> (B, Cout, out_size)."""
    conv_t = F.conv_transpose2d if dim == 2 else F.conv_transpose3d
    # k3 s2 p1 gives 2n - 1 + output_padding; a stride-2 k3 p1 conv maps S to
    # ceil(S / 2), so output_padding is 1 for even S and 0 for odd S.
    op = tuple(o - (2 * n - 1) for o, n in zip(out_size, x.shape[2:], strict=True))
    kw = {"stride": 2, "padding": 1, "output_padding": op}
    if isinstance(w, LowRankWeight):
        # rows are input channels here: convT(x, U D V^T) = convT((U D)^T x, V^T)
        cout, p = w.base.shape[1], w.right.shape[1]
        mix = (w.left @ w.core).transpose(1, 2)  # (B, p, Cin)
        z = _channel_mix(mix, x)
        filters = w.right.t().reshape(p, cout, *w.base.shape[2:])
        return conv_t(torch.cat([x, z], dim=1), torch.cat([w.base, filters]), **kw)
    if not _batched(w, dim + 2):
        return conv_t(x, w, **kw)
    return _grouped(conv_t, x, w.reshape(-1, *w.shape[2:]), **kw)


def _norm_act(x: Tensor, gain: Tensor, shift: Tensor) -> Tensor:
    """InstanceNorm with a shared (C,) or per-sample (B, C) affine, then LeakyReLU.

    The output has the memory format of ``x``.  A channels-last map is normalised
    in the standard layout and copied back: on CPU that round trip, forward and
    backward, was 1.5 to 3.6x faster than ``group_norm`` with one group per
    channel (the only channels-last kernel with these statistics) at the
    adapter's sizes, 8 x (16 @ 20^3 .. 64 @ 5^3)."""
    if _channels_last(x):
        return _norm_act(x.contiguous(), gain, shift).contiguous(memory_format=_CHANNELS_LAST[x.dim()])
    if gain.dim() == 2:
        b, c = x.shape[:2]
        y = F.instance_norm(x.reshape(1, b * c, *x.shape[2:]), weight=gain.reshape(-1),
                            bias=shift.reshape(-1)).reshape(x.shape)
    else:
        y = F.instance_norm(x, weight=gain, bias=shift)
    return F.leaky_relu(y, LEAKY_SLOPE)


def unet_forward(x: Tensor, params: Mapping[str, Weight], layout: UNetLayout) -> Tensor:
    """(B, w, *S) -> (B, w, *S).  ``params`` maps every encoder and decoder name
    to a shared tensor, a per-sample (B, ...) tensor or a :class:`LowRankWeight`
    (mixing them is fine)."""
    d = layout.dim
    skips = [x]
    h = x
    for i in range(DEPTH):
        h = _conv(h, params[f"enc{i}_conv3"], d, stride=2, padding=1)
        h = _conv(h, params[f"enc{i}_conv1"], d, stride=1, padding=0)
        h = _norm_act(h, params[f"enc{i}_gain"], params[f"enc{i}_shift"])
        skips.append(h)
    h = skips.pop()
    for j in range(DEPTH):
        skip = skips.pop()
        h = _conv_t(h, params[f"dec{j}_convT"], d, tuple(skip.shape[2:]))
        h = _norm_act(h, params[f"dec{j}_gain"], params[f"dec{j}_shift"]) + skip
    return h
