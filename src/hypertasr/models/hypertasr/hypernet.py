"""Optimisation-biased hypernetwork (after HyPoGen, Ren et al., ICLR 2025).

Instead of regressing the UNet encoder weights theta from the condition in one
shot, the hypernetwork starts from learnable weights theta_0 and applies K
learned "optimisation steps":

    theta_{k+1} = theta_k - eta_k * normalise(update_k(condition, embed(theta_k)))

Each update block k (its own parameters) sees the condition code and an
embedding of the current weights theta_k and predicts, per UNet block, an
update code; a decoder shared across steps turns codes into weight updates,
and the weight embedding is shared too, as HyPoGen shares its
``ModuleEncoder``/``ModuleDecoder`` across its optimisation blocks.

What the paper (and HyPoGen, which targets small MLPs) leaves open, and what we chose:

- Factorised updates.  Conv weights are far too large to regress per sample.
  Each weight matrix ``W`` (the conv weight seen as ``(shape[0],
  prod(shape[1:]))``) gets learnable bases ``U (rows, p)`` and ``V (cols, p)``,
  shared by all samples and steps, and every update lives in their span:
  ``W_b = theta_0 + U D_b V^T`` with a per-sample p x p core ``D_b`` (rank <= p,
  ``p = rank``).  A step predicts ``Delta D`` (p^2 numbers per matrix) rather
  than rank-r factors of the full matrix: the decoder's output no longer grows
  with ``in * k^d`` and, applied in this form, the per-sample convs collapse
  to one shared conv plus a per-sample p-channel mixing (see ``unet.py``).
  Learnable U, V let training choose the subspace.  The InstanceNorm gains and
  shifts (the block's "bias": a conv bias would be cancelled by the norm) are
  generated in full.
- Weight embedding.  HyPoGen flattens the weights into an MLP, which would be
  huge here.  Each matrix is summarised by its sketch ``U^T W V`` (p x p,
  layer-normalised), exact and cheap because
  ``U^T W_b V = U^T theta_0 V + (U^T U) D_b (V^T V)``; one linear map of all
  sketches and all gain/shift vectors gives the embedding of the current
  weights, which every block's update reads (each update sees the whole
  network's current weights).
- Update normalisation.  HyPoGen layer-normalises every update.  Each update
  tensor here is scaled to unit RMS times a reference size (for a matrix the
  init std of theta_0 times sqrt(rows * cols) / p, so that with orthonormal
  bases the weight change has the RMS of theta_0's init; 1 for gains/shifts).
  eta_k is thus a step relative to the size of theta_0; the step sizes are
  learnable scalars, one per step (init ``step_init``).
- No pseudo forward/backward chain.  HyPoGen's blocks run a pseudo forward
  and backward pass through the target network's layers (explicit derivative
  estimates).  That is 2 x (number of layers) sequential small ops per step,
  which dominated CPU time in a first version; here an update block is one
  GELU layer per UNet block, batched over blocks: ``code = gelu(W_k emb + C_k(cond))``,
  followed by the shared linear decoder of each block.

Cost: a training step runs this K times, so a step is a fixed, small number of
batched ops (about 30, whatever the number of layers): all cores and gain/shift
vectors are one packed state tensor, per-tensor RMS are matmuls with a
constant one-hot matrix, the per-block layers are padded into one batched
matmul, and the K steps' parameters are stacked.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hypertasr.models.hypertasr.unet import LowRankWeight, ParamSpec, Weight
from hypertasr.models.layers import MLP

__all__ = ["OptimisationHypernet"]

_EPS = 1e-8


def _init_std(spec: ParamSpec) -> float:
    """Std of theta_0's init: kaiming_uniform(a=sqrt 5) has std 1/sqrt(3 fan_in)."""
    return 1.0 / math.sqrt(3.0 * spec.matrix_shape[1])


def _param(*shape: int, fan_in: int) -> nn.Parameter:
    return nn.Parameter(torch.randn(*shape) / math.sqrt(fan_in))


def _orthonormal(n: int, p: int) -> nn.Parameter:
    """(n, p) with orthonormal columns (n >= p) or rows (n < p)."""
    q, _ = torch.linalg.qr(torch.randn(max(n, p), min(n, p)))
    return nn.Parameter(q if n >= p else q.t())


class OptimisationHypernet(nn.Module):
    """cond (B, Dc) + theta_0 {name: tensor} -> per-sample weights: a
    :class:`LowRankWeight` (theta_0 + U D_b V^T) per matrix, a (B, C) tensor per
    gain/shift vector.

    ``specs`` lists the generated tensors; tensors with the same ``block`` share
    an update code.
    """

    def __init__(
        self,
        specs: list[ParamSpec],
        cond_dim: int,
        steps: int = 8,
        rank: int = 8,
        emb_dim: int = 64,
        hidden: int = 64,
        step_init: float = 0.05,
    ) -> None:
        super().__init__()
        if steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps}")
        self.rank, self.n_steps, self.emb_dim = rank, steps, emb_dim
        self.block_names = list(dict.fromkeys(s.block for s in specs))
        self.mats = [s for s in specs if s.is_matrix]
        self.vecs = [s for s in specs if not s.is_matrix]
        nb, e, h, p = len(self.block_names), emb_dim, hidden, rank
        n_m, p2 = len(self.mats), rank * rank
        vlen = [v.shape[0] for v in self.vecs]
        self.n_core = n_m * p2
        n_state = self.n_core + sum(vlen)

        # Packed state: [core of each matrix (p^2), entries of each vector].
        seg_len = [p2] * n_m + vlen
        owner = torch.repeat_interleave(torch.arange(len(seg_len)), torch.tensor(seg_len))
        ref = [_init_std(m) * math.sqrt(m.matrix_shape[0] * m.matrix_shape[1]) / p
               for m in self.mats] + [1.0] * len(self.vecs)
        # Constant tables (buffers follow .to(device); not persistent: they are a
        # function of the layout, not learned state).
        self.register_buffer("seg_onehot", F.one_hot(owner, len(seg_len)).float(),
                             persistent=False)  # (n_state, T)
        self.register_buffer("seg_mean", F.one_hot(owner, len(seg_len)).float()
                             / torch.tensor(seg_len, dtype=torch.float32), persistent=False)
        self.register_buffer("seg_ref", torch.tensor(ref), persistent=False)
        # Each block's decoder writes its own cores and vectors into a slot of
        # width max_out (padded, so all blocks are one batched matmul);
        # dec_index gathers the packed state order from the flattened slots.
        v_off = [self.n_core + o for o in [0, *torch.tensor(vlen).cumsum(0).tolist()]]
        slots: list[list[int]] = []
        for blk in self.block_names:
            pos: list[int] = []
            for mi, m in enumerate(self.mats):
                if m.block == blk:
                    pos += range(mi * p2, (mi + 1) * p2)
            for vi, v in enumerate(self.vecs):
                if v.block == blk:
                    pos += range(v_off[vi], v_off[vi + 1])
            slots.append(pos)
        max_out = max(len(x) for x in slots)
        index = torch.empty(n_state, dtype=torch.long)
        for bi, pos in enumerate(slots):
            index[torch.tensor(pos)] = bi * max_out + torch.arange(len(pos))
        self.register_buffer("dec_index", index, persistent=False)

        # update subspaces and weight embedding (shared across steps)
        self.left = nn.ParameterList(_orthonormal(m.matrix_shape[0], p) for m in self.mats)
        self.right = nn.ParameterList(_orthonormal(m.matrix_shape[1], p) for m in self.mats)
        # one embedding of the whole network's weights, read by every block's
        # update layer (a per-block embedding made this linear's weight
        # gradient, recomputed at each of the K steps, the largest cost)
        self.embed = nn.Linear(n_state, e)
        # update blocks: per step k and UNet block, gelu(W_k emb + C_k(cond))
        self.cond_codes = MLP(cond_dim, h, steps * nb * h)
        self.step_w = _param(steps, nb, e, h, fan_in=e)
        # update decoder (shared across steps): code -> the block's updates
        self.dec_out_w = _param(nb, h, max_out, fan_in=h)
        self.dec_out_b = nn.Parameter(torch.zeros(nb, 1, max_out))
        self.step_sizes = nn.Parameter(torch.full((steps,), float(step_init)))

    def forward(self, cond: Tensor, theta0: Mapping[str, Tensor]) -> dict[str, Weight]:
        bsz, p, n_m, nb = cond.shape[0], self.rank, len(self.mats), len(self.block_names)
        w0 = [theta0[m.name].reshape(m.matrix_shape) for m in self.mats]
        sk0 = torch.stack([u.t() @ w @ v for u, w, v in zip(self.left, w0, self.right, strict=True)])
        gram_u = torch.stack([u.t() @ u for u in self.left])  # (M, p, p)
        gram_v = torch.stack([v.t() @ v for v in self.right])
        cores = torch.zeros(bsz, self.n_core, dtype=cond.dtype, device=cond.device)
        vec = torch.cat([theta0[v.name] for v in self.vecs]).expand(bsz, -1)
        state = torch.cat([cores, vec], dim=1)  # (B, n_state)
        # (K, nb, B, h): each step's condition code, per UNet block
        cond_codes = self.cond_codes(cond).view(bsz, self.n_steps, nb, -1).permute(1, 2, 0, 3)
        step_w = self.step_w.unbind(0)  # unbind: one stack in backward, not K zero-filled copies
        step_ref = (self.step_sizes[:, None] * self.seg_ref).unbind(0)  # eta_k * size, (T,)

        for k in range(self.n_steps):
            # embed the current weights: exact sketches U^T W V and the vectors
            core = state[:, : self.n_core].view(bsz, n_m, p, p)
            sketch = F.layer_norm((sk0 + gram_u @ core @ gram_v).flatten(2), (p * p,))
            emb = self.embed(torch.cat([sketch.flatten(1), state[:, self.n_core:]], dim=1))
            emb = emb.expand(nb, bsz, self.emb_dim)  # (nb, B, E), a view
            code = F.gelu(torch.baddbmm(cond_codes[k], emb, step_w[k]))  # (nb, B, h)
            slots = torch.baddbmm(self.dec_out_b, code, self.dec_out_w)  # (nb, B, max_out)
            upd = slots.transpose(0, 1).reshape(bsz, -1).index_select(1, self.dec_index)
            inv_rms = torch.rsqrt(upd.square() @ self.seg_mean + _EPS)  # (B, T)
            scale = (step_ref[k] * inv_rms) @ self.seg_onehot.t()  # (B, n_state)
            state = torch.addcmul(state, upd, scale, value=-1.0)

        core = state[:, : self.n_core].view(bsz, n_m, p, p)
        out: dict[str, Weight] = {}
        for i, m in enumerate(self.mats):
            out[m.name] = LowRankWeight(theta0[m.name], self.left[i], core[:, i], self.right[i])
        vecs = state[:, self.n_core:].split([v.shape[0] for v in self.vecs], dim=1)
        for v, x in zip(self.vecs, vecs, strict=True):
            out[v.name] = x
        return out
