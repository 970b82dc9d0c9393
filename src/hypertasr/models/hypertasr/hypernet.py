"""Optimisation-biased hypernetwork (after HyPoGen, Ren et al., ICLR 2025).

Instead of regressing the UNet encoder weights theta from the condition in one
shot, the hypernetwork starts from learnable weights theta_0 and applies K
learned "optimisation steps":

    theta_{k+1} = theta_k - eta_k * normalise(update_k(condition, embed(theta_k)))

Each step k (its own parameters) mimics one step of gradient descent on the
target network: a pseudo forward pass carries an activation code from the
condition through the blocks of the target network, each block seeing an
embedding of its current weights; a pseudo backward pass then runs from a
condition-derived "loss gradient" back through the blocks and emits, per
block, an update code (the analogue of dL/dW = grad (x) input).  A decoder
turns update codes into weight updates and an encoder embeds the current
weights; both are shared across steps, as HyPoGen shares its
``ModuleEncoder``/``ModuleDecoder``.

What the paper (and HyPoGen, which targets small MLPs) leaves open, and what we chose:
- Output size.  Conv weights are large, so for each weight matrix ``W`` (the
  conv weight seen as ``(shape[0], prod(shape[1:]))``) the decoder predicts
  rank-r factors ``A (rows, r)``, ``B (cols, r)`` with ``update = A @ B.T``, and
  a full vector for each InstanceNorm gain/shift (the block's "bias" update: a
  conv bias would be cancelled by the norm, see ``unet.py``).  The decoder is
  one MLP per block, emitting that block's factors.
- Weight embedding.  Flattening conv weights into an MLP (HyPoGen's encoder)
  would be huge; each matrix is summarised by a learnable bilinear sketch
  ``U.T @ W @ V`` (s x s, layer-normalised), which is linear in W, so the
  sketch of ``theta_0 + sum_k A_k B_k^T`` is updated from the factors without
  forming intermediate weights.  One linear map of all sketches and all
  gain/shift vectors gives every block's embedding.
- Update normalisation.  HyPoGen layer-normalises every update.  We divide
  each matrix update ``A B^T`` by ``||A||_F ||B||_F / sqrt(numel)`` (an upper
  bound of its RMS, exact for rank 1, cheap from segment sums) and each
  vector update by its RMS, then multiply by the init std of the tensor, so
  eta_k is a step relative to the size of theta_0, independent of rank and
  fan-in.  Step sizes are learnable scalars, one per step (init ``step_init``).
- Pseudo passes.  HyPoGen predicts explicit derivative matrices; here each
  block of each step is one GELU layer forward, ``act' = gelu(W [act, emb])``,
  and one linear layer backward, ``[grad', code] = W [act, emb, gelu(grad)]``.
  The condition enters as each step's starting activation and loss gradient.

Cost: a training step runs this K times, so it is written as a fixed, small
number of batched ops per step: tensors of all blocks are packed along one
"rows", one "cols" and one "vector entries" axis, segment sums are matmuls
with constant one-hot matrices, and the K steps' parameters are stacked.  The
per-sample weights are returned factored, ``W = W_0 + A_all @ B_all.T`` with
the K steps' factors concatenated (rank K*r), and applied in that form.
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
    """Std of the tensor's init: kaiming_uniform(a=sqrt 5) has std 1/sqrt(3 fan_in)."""
    if spec.is_matrix:
        return 1.0 / math.sqrt(3.0 * spec.matrix_shape[1])
    return 1.0


def _onehot(sizes: list[int]) -> Tensor:
    """Segment sizes -> (n_segments, sum(sizes)) one-hot membership."""
    owner = torch.repeat_interleave(torch.arange(len(sizes)), torch.tensor(sizes, dtype=torch.long))
    return F.one_hot(owner, len(sizes)).t().float()


def _param(*shape: int, fan_in: int) -> nn.Parameter:
    return nn.Parameter(torch.randn(*shape) / math.sqrt(fan_in))


class OptimisationHypernet(nn.Module):
    """cond (B, Dc) + theta_0 {name: shape} -> per-sample weights: a
    :class:`LowRankWeight` (theta_0 + rank K*r update) per matrix, a (B, C)
    tensor per vector.

    ``specs`` lists the generated tensors in the data-flow order of the target
    network; tensors with the same ``block`` form one block of the pseudo passes.
    """

    def __init__(
        self,
        specs: list[ParamSpec],
        cond_dim: int,
        steps: int = 8,
        rank: int = 4,
        sketch: int = 4,
        emb_dim: int = 64,
        hidden: int = 64,
        step_init: float = 0.05,
    ) -> None:
        super().__init__()
        if steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps}")
        self.rank, self.sketch, self.n_steps = rank, sketch, steps
        self.emb_dim, self.hidden = emb_dim, hidden
        self.block_names = list(dict.fromkeys(s.block for s in specs))
        # Data-flow order within each block; packing order: block by block.
        self.mats = [s for b in self.block_names for s in specs if s.block == b and s.is_matrix]
        self.vecs = [s for b in self.block_names for s in specs if s.block == b and not s.is_matrix]
        nb, e, h, r, s2 = len(self.block_names), emb_dim, hidden, rank, sketch * sketch
        rows = [m.matrix_shape[0] for m in self.mats]
        cols = [m.matrix_shape[1] for m in self.mats]
        vlen = [v.shape[0] for v in self.vecs]
        n_rows, n_cols, n_vec, n_m = sum(rows), sum(cols), sum(vlen), len(self.mats)

        # Constant tables: buffers so they follow .to(device), not persistent
        # because they are a function of the layout, not learned state.
        row_oh, col_oh, vec_oh = _onehot(rows), _onehot(cols), _onehot(vlen)
        self.register_buffer("row_onehot", row_oh, persistent=False)  # (M, rows)
        self.register_buffer("col_onehot", col_oh, persistent=False)  # (M, cols)
        self.register_buffer("vec_onehot", vec_oh, persistent=False)  # (NV, entries)
        self.register_buffer("norm_onehot", torch.block_diag(row_oh, col_oh).t().contiguous(),
                             persistent=False)  # (rows + cols, 2M)
        self.register_buffer("mat_std", torch.tensor([_init_std(m) for m in self.mats]),
                             persistent=False)
        self.register_buffer("mat_numel", torch.tensor([float(a * b) for a, b in zip(rows, cols)]),
                             persistent=False)
        self.register_buffer("vec_len", torch.tensor([float(v) for v in vlen]), persistent=False)
        # Decoder output: each block's MLP emits [A rows, B cols, vectors] of its
        # own tensors; ``dec_perm`` reorders the concatenation into the packed
        # layout [all A rows (rows*r), all B cols (cols*r), all vector entries].
        units: list[tuple[int, int, int]] = []  # (block, kind, packed index)
        a_off = [0, *torch.tensor(rows).cumsum(0).tolist()]
        b_off = [0, *torch.tensor(cols).cumsum(0).tolist()]
        v_off = [0, *torch.tensor(vlen).cumsum(0).tolist()]
        base_b, base_v = n_rows * r, (n_rows + n_cols) * r
        for bi, blk in enumerate(self.block_names):
            for mi, m in enumerate(self.mats):
                if m.block == blk:
                    units += [(bi, 0, j) for j in range(a_off[mi] * r, a_off[mi + 1] * r)]
            for mi, m in enumerate(self.mats):
                if m.block == blk:
                    units += [(bi, 1, base_b + j) for j in range(b_off[mi] * r, b_off[mi + 1] * r)]
            for vi, v in enumerate(self.vecs):
                if v.block == blk:
                    units += [(bi, 2, base_v + j) for j in range(v_off[vi], v_off[vi + 1])]
        packed_pos = torch.tensor([u[2] for u in units])
        self.register_buffer("dec_perm", torch.argsort(packed_pos), persistent=False)
        self.block_out = [sum(1 for u in units if u[0] == bi) for bi in range(nb)]
        self.n_rows, self.n_cols, self.n_vec = n_rows, n_cols, n_vec
        self.n_out = (n_rows + n_cols) * r + n_vec

        # weight embedding (shared across steps)
        self.sketch_rows = _param(n_rows, sketch, fan_in=max(rows))
        self.sketch_cols = _param(n_cols, sketch, fan_in=max(cols))
        self.embed = nn.Linear(n_m * s2 + n_vec, nb * e)
        # update decoder (shared across steps), block-diagonal: code -> hidden -> factors
        self.dec_hidden_w = _param(nb, e, h, fan_in=e)
        self.dec_hidden_b = nn.Parameter(torch.zeros(nb, h))
        self.dec_out = nn.ModuleList(nn.Linear(h, n) for n in self.block_out)
        # the condition's starting activation and loss gradient for each step
        self.cond_codes = MLP(cond_dim, h, steps * 2 * h)
        # pseudo forward / backward layers, stacked over (step, block)
        k = steps
        self.fwd_act = _param(k, nb, h, h, fan_in=h + e)
        self.fwd_emb = _param(k, nb, e, h, fan_in=h + e)
        self.fwd_b = nn.Parameter(torch.zeros(k, nb, h))
        self.bwd_act = _param(k, nb, h, h + e, fan_in=2 * h + e)
        self.bwd_emb = _param(k, nb, e, h + e, fan_in=2 * h + e)
        self.bwd_grad = _param(k, nb, h, h + e, fan_in=2 * h + e)
        self.bwd_b = nn.Parameter(torch.zeros(k, nb, h + e))
        self.step_sizes = nn.Parameter(torch.full((steps,), float(step_init)))

    def _embed(self, mat_sketch: Tensor, vec: Tensor) -> Tensor:
        """Sketches (B, M, s, s) + packed vectors (B, Nv) -> block embeddings (B, nb, E)."""
        # layer norm per tensor: sketches of different layers differ in scale a lot
        sk = F.layer_norm(mat_sketch.flatten(2), (self.sketch**2,)).flatten(1)
        return self.embed(torch.cat([sk, vec], dim=1)).view(vec.shape[0], -1, self.emb_dim)

    def _step(self, k: int, start: Tensor, grad: Tensor, emb: Tensor) -> Tensor:
        """Pseudo forward + backward of step k: (B, h), (B, h), (B, nb, E) -> codes (B, nb, E)."""
        nb, h = emb.shape[1], self.hidden
        emb_f = torch.einsum("bne,neh->bnh", emb, self.fwd_emb[k]) + self.fwd_b[k]
        acts = [start]
        for i in range(nb - 1):  # the last block's output activation is never used
            acts.append(F.gelu(torch.addmm(emb_f[:, i], acts[-1], self.fwd_act[k, i])))
        act = torch.stack(acts, dim=1)  # inputs of each block (B, nb, h)
        pre = (torch.einsum("bnh,nho->bno", act, self.bwd_act[k])
               + torch.einsum("bne,neo->bno", emb, self.bwd_emb[k]) + self.bwd_b[k])
        codes: list[Tensor] = []
        for i in reversed(range(nb)):
            out = torch.addmm(pre[:, i], F.gelu(grad), self.bwd_grad[k, i])
            grad = out[:, :h]
            codes.append(out[:, h:])
        return torch.stack(codes[::-1], dim=1)

    def forward(self, cond: Tensor, theta0: Mapping[str, Tensor]) -> dict[str, Tensor]:
        bsz, s, r, n_m = cond.shape[0], self.sketch, self.rank, len(self.mats)
        nr, nc = self.n_rows, self.n_cols
        w0 = [theta0[m.name].reshape(m.matrix_shape) for m in self.mats]
        rows_u = self.sketch_rows.split([m.matrix_shape[0] for m in self.mats])
        cols_v = self.sketch_cols.split([m.matrix_shape[1] for m in self.mats])
        sk0 = torch.stack([u.t() @ w @ v for u, w, v in zip(rows_u, w0, cols_v, strict=True)])
        mat_sketch = sk0.expand(bsz, *sk0.shape)  # (B, M, s, s)
        vec = torch.cat([theta0[v.name] for v in self.vecs]).expand(bsz, -1)  # (B, Nv)
        # Block-masked sketch matrices, so U_m^T A_m for every m is one matmul:
        # (M s, rows) @ (B, rows, r) -> (B, M s, r).
        u_mask = (self.row_onehot[:, None, :] * self.sketch_rows.t()[None]).flatten(0, 1)
        v_mask = (self.col_onehot[:, None, :] * self.sketch_cols.t()[None]).flatten(0, 1)
        cond_codes = self.cond_codes(cond).view(bsz, self.n_steps, 2, self.hidden)

        a_all: list[Tensor] = []
        b_all: list[Tensor] = []
        for k in range(self.n_steps):
            eta = self.step_sizes[k]
            codes = self._step(k, cond_codes[:, k, 0], cond_codes[:, k, 1],
                               self._embed(mat_sketch, vec))
            hid = F.gelu(torch.einsum("bne,neh->bnh", codes, self.dec_hidden_w) + self.dec_hidden_b)
            out = torch.cat([dec(hid[:, i]) for i, dec in enumerate(self.dec_out)], dim=1)
            out = out.index_select(1, self.dec_perm)  # packed layout (B, n_out)
            a = out[:, : nr * r].view(bsz, nr, r)
            b = out[:, nr * r: (nr + nc) * r].view(bsz, nc, r)
            dv = out[:, (nr + nc) * r:]
            # matrices: ||A||_F^2 and ||B||_F^2 per matrix, in one matmul
            sq = torch.cat([a.square().sum(-1), b.square().sum(-1)], dim=1) @ self.norm_onehot
            rms = ((sq[:, :n_m] * sq[:, n_m:] + _EPS) / self.mat_numel).sqrt()  # (B, M)
            a = a * ((-eta * self.mat_std / rms) @ self.row_onehot)[..., None]
            a_all.append(a)
            b_all.append(b)
            ua = (u_mask @ a).view(bsz, n_m, s, r)
            bv = (v_mask @ b).view(bsz, n_m, s, r).transpose(-1, -2)
            mat_sketch = mat_sketch + ua @ bv
            # vectors (norm gain/shift): unit RMS per tensor, init std 1
            vrms = ((dv.square() @ self.vec_onehot.t()) / self.vec_len + _EPS).sqrt()
            vec = vec - eta * dv / (vrms @ self.vec_onehot)

        a_cat = torch.cat(a_all, dim=-1)  # (B, rows, K r)
        b_cat = torch.cat(b_all, dim=-1)  # (B, cols, K r)
        a_split = a_cat.split([m.matrix_shape[0] for m in self.mats], dim=1)
        b_split = b_cat.split([m.matrix_shape[1] for m in self.mats], dim=1)
        out_w: dict[str, Weight] = {}
        for m, a, b in zip(self.mats, a_split, b_split, strict=True):
            out_w[m.name] = LowRankWeight(theta0[m.name], a, b)
        for v, x in zip(self.vecs, vec.split([v.shape[0] for v in self.vecs], dim=1), strict=True):
            out_w[v.name] = x
        return out_w
