"""Optimisation-biased hypernetwork (after HyPoGen, Ren et al., ICLR 2025).

Instead of regressing the UNet encoder weights theta from the condition in one
shot, the hypernetwork starts from learnable weights theta_0 and applies K
learned "optimisation steps":

    theta_{k+1} = theta_k - eta_k * normalise(update_k(condition, embed(theta_k)))

Each step (an :class:`OptStep`, its own parameters per k) mimics one step of
gradient descent on the target network: a pseudo forward pass carries an
activation code from the condition through the blocks of the target network,
each block seeing an embedding of its current weights; a pseudo backward pass
then runs from a condition-derived "loss gradient" back through the blocks and
emits, per block, an update code (the analogue of dL/dW = grad (x) input).
A decoder turns update codes into weight updates and an encoder embeds the
current weights; both are shared across steps, as HyPoGen shares its
``ModuleEncoder``/``ModuleDecoder``.

What the paper (and HyPoGen, which targets small MLPs) leaves open, and what we chose:
- Output size.  Conv weights are large, so for each weight matrix ``W`` (the
  conv weight seen as ``(shape[0], prod(shape[1:]))``) the decoder predicts
  rank-r factors ``A (rows, r)``, ``B (cols, r)`` with ``update = A @ B.T``, and
  a full vector for each InstanceNorm gain/shift (the block's "bias" update: a
  conv bias would be cancelled by the norm, see ``unet.py``).
- Weight embedding.  Flattening conv weights into an MLP (HyPoGen's encoder)
  would be huge; each matrix is summarised by a learnable bilinear sketch
  ``U.T @ W @ V`` (s x s) and each vector by a learnable linear sketch
  ``P.T @ v`` (s*s).  The sketch is linear in W, so the sketch of
  ``theta_0 + sum_k A_k B_k^T`` is updated from the factors without forming
  intermediate weights.
- Update normalisation.  HyPoGen layer-normalises every update.  We scale each
  update to unit RMS (computed exactly from the factors, via
  ``||A B^T||_F^2 = sum((A^T A) * (B^T B))``) times the init std of the tensor,
  so eta_k is a step relative to the size of theta_0, independent of rank and
  fan-in.  Step sizes are learnable scalars, one per step (init ``step_init``).
- The pseudo backward signal per block is an MLP of (input code, weight
  embedding, upstream code), in place of HyPoGen's explicit derivative matrices.

Cost: the tensors of all blocks are packed along one "rows", one "cols" and one
"vector entries" axis, so a step is a fixed number of batched ops whatever the
number of layers (segment sums are matmuls with constant one-hot matrices); the
per-sample weights are formed once at the end, ``W = W_0 + A_all @ B_all.T``,
with the K steps' factors concatenated.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hypertasr.models.hypertasr.unet import ParamSpec
from hypertasr.models.layers import MLP

__all__ = ["OptimisationHypernet", "OptStep"]

_EPS = 1e-8


def _init_std(spec: ParamSpec) -> float:
    """Std of the tensor's init: kaiming_uniform(a=sqrt 5) has std 1/sqrt(3 fan_in)."""
    if spec.is_matrix:
        return 1.0 / math.sqrt(3.0 * spec.matrix_shape[1])
    return 1.0


def _owner_onehot(sizes: list[int]) -> tuple[Tensor, Tensor]:
    """Segment sizes -> (owner (N,) long, one-hot (n_segments, N) float)."""
    owner = torch.repeat_interleave(torch.arange(len(sizes)), torch.tensor(sizes, dtype=torch.long))
    return owner, F.one_hot(owner, len(sizes)).t().float()


class OptStep(nn.Module):
    """One learned optimisation step: condition (B, Dc) + block weight embeddings
    (B, nb, E) -> block update codes (B, nb, E)."""

    def __init__(self, n_blocks: int, cond_dim: int, emb_dim: int, hidden: int) -> None:
        super().__init__()
        self.hidden = hidden
        self.start = MLP(cond_dim, hidden, hidden)  # pseudo input activation
        self.loss_grad = MLP(cond_dim, hidden, hidden)  # pseudo dL/d(output)
        self.fwd = nn.ModuleList(MLP(hidden + emb_dim, hidden, hidden) for _ in range(n_blocks))
        self.bwd = nn.ModuleList(
            MLP(2 * hidden + emb_dim, hidden, hidden + emb_dim) for _ in range(n_blocks)
        )

    def forward(self, cond: Tensor, embs: Tensor) -> Tensor:
        n = embs.shape[1]
        acts = [self.start(cond)]
        for i in range(n):
            acts.append(self.fwd[i](torch.cat([acts[-1], embs[:, i]], dim=-1)))
        grad = self.loss_grad(cond)
        codes: list[Tensor] = []
        for i in reversed(range(n)):
            out = self.bwd[i](torch.cat([acts[i], embs[:, i], grad], dim=-1))
            grad = out[:, : self.hidden]
            codes.append(out[:, self.hidden:])
        return torch.stack(codes[::-1], dim=1)


class OptimisationHypernet(nn.Module):
    """cond (B, Dc) + theta_0 {name: shape} -> per-sample weights {name: (B, *shape)}.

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
        self.rank, self.sketch = rank, sketch
        self.mats = [s for s in specs if s.is_matrix]
        self.vecs = [s for s in specs if not s.is_matrix]
        self.tensors = self.mats + self.vecs  # state order: matrices then vectors
        blocks = list(dict.fromkeys(s.block for s in specs))
        n_t, s2, code = len(self.tensors), sketch * sketch, hidden // 2

        rows = [s.matrix_shape[0] for s in self.mats]
        cols = [s.matrix_shape[1] for s in self.mats]
        vlen = [s.shape[0] for s in self.vecs]
        row_owner, row_onehot = _owner_onehot(rows)
        col_owner, col_onehot = _owner_onehot(cols)
        vec_owner, vec_onehot = _owner_onehot(vlen)
        block_of = torch.tensor([blocks.index(s.block) for s in self.tensors])
        # constant index/one-hot tables: buffers so they follow .to(device); not persistent
        # because they are a function of the layout, not learned state.
        for name, t in [("row_owner", row_owner), ("row_onehot", row_onehot),
                        ("col_owner", col_owner), ("col_onehot", col_onehot),
                        ("vec_owner", vec_owner), ("vec_onehot", vec_onehot),
                        ("block_of", block_of),
                        ("block_onehot", F.one_hot(block_of, len(blocks)).t().float()),
                        ("mat_std", torch.tensor([_init_std(s) for s in self.mats])),
                        ("mat_numel", torch.tensor([float(r * c) for r, c in zip(rows, cols)])),
                        ("vec_len", torch.tensor([float(v) for v in vlen]))]:
            self.register_buffer(name, t, persistent=False)
        n_rows, n_cols, n_vec = sum(rows), sum(cols), sum(vlen)

        # weight embedding (shared across steps)
        self.sketch_rows = nn.Parameter(torch.randn(n_rows, sketch) / math.sqrt(max(rows)))
        self.sketch_cols = nn.Parameter(torch.randn(n_cols, sketch) / math.sqrt(max(cols)))
        self.sketch_vec = nn.Parameter(torch.randn(n_vec, s2) / math.sqrt(max(vlen)))
        self.embed_w = nn.Parameter(torch.randn(n_t, s2, emb_dim) / math.sqrt(s2))
        self.embed_b = nn.Parameter(torch.zeros(len(blocks), emb_dim))
        # update decoder (shared across steps): block code -> tensor code -> factors
        self.dec_w = nn.Parameter(torch.randn(n_t, emb_dim, code) / math.sqrt(emb_dim))
        self.dec_b = nn.Parameter(torch.zeros(n_t, code))
        self.dec_rows = nn.Parameter(torch.randn(n_rows, code, rank) / math.sqrt(code))
        self.dec_cols = nn.Parameter(torch.randn(n_cols, code, rank) / math.sqrt(code))
        self.dec_vec = nn.Parameter(torch.randn(n_vec, code) / math.sqrt(code))
        self.dec_vec_b = nn.Parameter(torch.zeros(n_vec))

        self.steps = nn.ModuleList(
            OptStep(len(blocks), cond_dim, emb_dim, hidden) for _ in range(steps)
        )
        self.step_sizes = nn.Parameter(torch.full((steps,), float(step_init)))

    # -- packing helpers ---------------------------------------------------
    def _split_rows(self, x: Tensor) -> list[Tensor]:
        return list(x.split([s.matrix_shape[0] for s in self.mats], dim=1))

    def _split_cols(self, x: Tensor) -> list[Tensor]:
        return list(x.split([s.matrix_shape[1] for s in self.mats], dim=1))

    def _segment(self, onehot: Tensor, x: Tensor) -> Tensor:
        """Per-segment sums: (S, N) one-hot, (B, N, ...) -> (B, S, ...)."""
        b, n = x.shape[:2]
        return (onehot @ x.reshape(b, n, -1)).reshape(b, onehot.shape[0], *x.shape[2:])

    def _embed(self, mat_sketch: Tensor, vec: Tensor) -> Tensor:
        """(B, M, s, s) + packed vectors (B, Nv) -> block embeddings (B, nb, E)."""
        vec_sketch = self._segment(self.vec_onehot, vec[..., None] * self.sketch_vec)
        feats = torch.cat([mat_sketch.flatten(2), vec_sketch], dim=1)  # (B, T, s*s)
        # normalise per tensor: sketches of different layers differ in scale a lot
        feats = F.layer_norm(feats, feats.shape[-1:])
        per_tensor = torch.einsum("bts,tse->bte", feats, self.embed_w)
        return self._segment(self.block_onehot, per_tensor) + self.embed_b

    def forward(self, cond: Tensor, theta0: Mapping[str, Tensor]) -> dict[str, Tensor]:
        bsz = cond.shape[0]
        w0 = [theta0[s.name].reshape(s.matrix_shape) for s in self.mats]
        rows_u = self.sketch_rows.split([s.matrix_shape[0] for s in self.mats])
        cols_v = self.sketch_cols.split([s.matrix_shape[1] for s in self.mats])
        sk0 = torch.stack([u.t() @ w @ v for u, w, v in zip(rows_u, w0, cols_v, strict=True)])
        mat_sketch = sk0.expand(bsz, *sk0.shape)  # (B, M, s, s)
        vec = torch.cat([theta0[s.name] for s in self.vecs]).expand(bsz, -1)  # (B, Nv)

        a_all: list[Tensor] = []
        b_all: list[Tensor] = []
        for k, step in enumerate(self.steps):
            codes = step(cond, self._embed(mat_sketch, vec))  # (B, nb, E)
            tcode = torch.einsum("bte,tec->btc", codes[:, self.block_of], self.dec_w)
            tcode = F.gelu(tcode + self.dec_b)  # (B, T, c)
            n_m = len(self.mats)
            a = torch.einsum("bnc,ncr->bnr", tcode[:, self.row_owner], self.dec_rows)
            b = torch.einsum("bnc,ncr->bnr", tcode[:, self.col_owner], self.dec_cols)
            dv = (tcode[:, n_m + self.vec_owner] * self.dec_vec).sum(-1) + self.dec_vec_b
            # matrices: unit-RMS update times init std, step -eta_k
            gram_a = self._segment(self.row_onehot, a[..., :, None] * a[..., None, :])
            gram_b = self._segment(self.col_onehot, b[..., :, None] * b[..., None, :])
            rms = ((gram_a * gram_b).sum((-1, -2)) / self.mat_numel + _EPS).sqrt()  # (B, M)
            coef = -self.step_sizes[k] * self.mat_std / rms
            a = a * coef[:, self.row_owner, None]
            a_all.append(a)
            b_all.append(b)
            ua = self._segment(self.row_onehot, self.sketch_rows[:, :, None] * a[:, :, None, :])
            bv = self._segment(self.col_onehot, b[:, :, :, None] * self.sketch_cols[:, None, :])
            mat_sketch = mat_sketch + ua @ bv  # (B, M, s, r) @ (B, M, r, s)
            # vectors (norm gain/shift): unit RMS per tensor, init std 1
            vrms = (self._segment(self.vec_onehot, dv * dv) / self.vec_len + _EPS).sqrt()
            vec = vec - self.step_sizes[k] * dv / vrms[:, self.vec_owner]

        a_cat = torch.cat(a_all, dim=-1)  # (B, rows, K r)
        b_cat = torch.cat(b_all, dim=-1)  # (B, cols, K r)
        out: dict[str, Tensor] = {}
        for s, w, a, b in zip(self.mats, w0, self._split_rows(a_cat), self._split_cols(b_cat),
                              strict=True):
            out[s.name] = torch.baddbmm(w.expand(bsz, *w.shape), a, b.transpose(1, 2)).reshape(
                bsz, *s.shape)
        for s, v in zip(self.vecs, vec.split([s.shape[0] for s in self.vecs], dim=1), strict=True):
            out[s.name] = v
        return out
