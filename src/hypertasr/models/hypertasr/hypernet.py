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
  huge here.  Each matrix is summarised by its s = p sketch ``U^T W V``
  (p x p, layer-normalised), exact and cheap because
  ``U^T W_b V = U^T theta_0 V + (U^T U) D_b (V^T V)``; one linear map of all
  sketches and the gain/shift vectors gives every block's embedding.
- Update normalisation.  HyPoGen layer-normalises every update.  Each update
  tensor here is scaled to unit RMS times a reference size (for a matrix the
  init std of theta_0 times sqrt(rows * cols) / p, so that with orthonormal
  bases the weight change has the RMS of theta_0's init; 1 for gains/shifts).
  eta_k is thus a step relative to the size of theta_0; the step sizes are
  learnable scalars, one per step (init ``step_init``).
- Pseudo passes.  HyPoGen predicts explicit derivative matrices; here each
  block of each step is one GELU layer forward, ``act' = gelu(W [act, emb])``,
  and one linear layer backward, ``[grad', code] = W [act, emb, gelu(grad)]``.
  The condition enters as each step's starting activation and loss gradient.

Cost: a training step runs this K times, so a step is a fixed, small number of
batched ops: all cores and gain/shift vectors are one packed state tensor,
per-tensor RMS are matmuls with a constant one-hot matrix, and the K steps'
parameters are stacked.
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

    ``specs`` lists the generated tensors in the data-flow order of the target
    network; tensors with the same ``block`` form one block of the pseudo passes.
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
        self.rank, self.n_steps, self.emb_dim, self.hidden = rank, steps, emb_dim, hidden
        self.block_names = list(dict.fromkeys(s.block for s in specs))
        self.mats = [s for s in specs if s.is_matrix]
        self.vecs = [s for s in specs if not s.is_matrix]
        nb, e, h, p = len(self.block_names), emb_dim, hidden, rank
        n_m, p2 = len(self.mats), rank * rank
        vlen = [v.shape[0] for v in self.vecs]
        self.n_core, self.n_vec = n_m * p2, sum(vlen)
        n_state = self.n_core + self.n_vec

        # Packed state: [core of each matrix (p^2), entries of each vector].
        seg_len = [p2] * n_m + vlen
        owner = torch.repeat_interleave(torch.arange(len(seg_len)), torch.tensor(seg_len))
        ref = [_init_std(m) * math.sqrt(m.matrix_shape[0] * m.matrix_shape[1]) / p
               for m in self.mats] + [1.0] * len(self.vecs)
        # Constant tables (buffers follow .to(device); not persistent: they are a
        # function of the layout, not learned state).
        self.register_buffer("seg_onehot", F.one_hot(owner, len(seg_len)).float(),
                             persistent=False)  # (n_state, T)
        self.register_buffer("seg_len", torch.tensor(seg_len, dtype=torch.float32), persistent=False)
        self.register_buffer("seg_ref", torch.tensor(ref), persistent=False)
        # Each block's decoder emits its own cores and vectors; dec_perm puts the
        # concatenation of the blocks' outputs into the packed state order.
        pos: list[int] = []
        v_off = [self.n_core + o for o in [0, *torch.tensor(vlen).cumsum(0).tolist()]]
        self.block_out: list[int] = []
        for blk in self.block_names:
            start = len(pos)
            for mi, m in enumerate(self.mats):
                if m.block == blk:
                    pos += range(mi * p2, (mi + 1) * p2)
            for vi, v in enumerate(self.vecs):
                if v.block == blk:
                    pos += range(v_off[vi], v_off[vi + 1])
            self.block_out.append(len(pos) - start)
        self.register_buffer("dec_perm", torch.argsort(torch.tensor(pos)), persistent=False)

        # update subspaces and weight embedding (shared across steps)
        self.left = nn.ParameterList(_orthonormal(m.matrix_shape[0], p) for m in self.mats)
        self.right = nn.ParameterList(_orthonormal(m.matrix_shape[1], p) for m in self.mats)
        self.embed = nn.Linear(n_state, nb * e)
        # update decoder (shared across steps): block code -> hidden -> block's updates
        self.dec_hidden_w = _param(nb, e, h, fan_in=e)
        self.dec_hidden_b = nn.Parameter(torch.zeros(nb, 1, h))
        self.dec_out = nn.ModuleList(nn.Linear(h, n) for n in self.block_out)
        # the condition's starting activation and loss gradient, for each step
        self.cond_codes = MLP(cond_dim, h, steps * 2 * h)
        # pseudo forward / backward layers, stacked over (step, block)
        k = steps
        self.fwd_act = _param(k, nb, h, h, fan_in=h + e)
        self.fwd_emb = _param(k, nb, e, h, fan_in=h + e)
        self.fwd_b = nn.Parameter(torch.zeros(k, nb, 1, h))
        self.bwd_act = _param(k, nb, h, h + e, fan_in=2 * h + e)
        self.bwd_emb = _param(k, nb, e, h + e, fan_in=2 * h + e)
        self.bwd_grad = _param(k, nb, h, h + e, fan_in=2 * h + e)
        self.bwd_b = nn.Parameter(torch.zeros(k, nb, 1, h + e))
        self.step_sizes = nn.Parameter(torch.full((steps,), float(step_init)))

    def _step(self, w: dict[str, Tensor], start: Tensor, grad: Tensor, emb: Tensor) -> Tensor:
        """Pseudo forward + backward of one step with its layer weights ``w``:
        (B, h), (B, h), (nb, B, E) -> codes (nb, B, E).  Block-major layout, so
        the per-block layers of a step are single batched matmuls."""
        nb, h = emb.shape[0], self.hidden
        emb_f = torch.baddbmm(w["fwd_b"], emb, w["fwd_emb"])  # (nb, B, h)
        fwd_act = w["fwd_act"].unbind(0)
        acts = [start]
        for i in range(nb - 1):  # the last block's output activation is never used
            acts.append(F.gelu(torch.addmm(emb_f[i], acts[-1], fwd_act[i])))
        pre = torch.baddbmm(torch.baddbmm(w["bwd_b"], torch.stack(acts), w["bwd_act"]),
                            emb, w["bwd_emb"])  # (nb, B, h + E)
        bwd_grad = w["bwd_grad"].unbind(0)
        codes: list[Tensor] = []
        for i in reversed(range(nb)):
            out = torch.addmm(pre[i], F.gelu(grad), bwd_grad[i])
            grad = out[:, :h]
            codes.append(out[:, h:])
        return torch.stack(codes[::-1])

    def _step_weights(self) -> list[dict[str, Tensor]]:
        """Per-step views of the stacked layer weights.  ``unbind`` (not indexing
        inside the loop): its backward is one stack, whereas every index would
        backpropagate into a zero-filled copy of the whole stacked tensor."""
        names = ("fwd_act", "fwd_emb", "fwd_b", "bwd_act", "bwd_emb", "bwd_grad", "bwd_b")
        per = {n: getattr(self, n).unbind(0) for n in names}
        return [{n: per[n][k] for n in names} for k in range(self.n_steps)]

    def forward(self, cond: Tensor, theta0: Mapping[str, Tensor]) -> dict[str, Weight]:
        bsz, p, n_m = cond.shape[0], self.rank, len(self.mats)
        w0 = [theta0[m.name].reshape(m.matrix_shape) for m in self.mats]
        sk0 = torch.stack([u.t() @ w @ v for u, w, v in zip(self.left, w0, self.right, strict=True)])
        gram_u = torch.stack([u.t() @ u for u in self.left])  # (M, p, p)
        gram_v = torch.stack([v.t() @ v for v in self.right])
        cores = torch.zeros(bsz, self.n_core, dtype=cond.dtype, device=cond.device)
        vec = torch.cat([theta0[v.name] for v in self.vecs]).expand(bsz, -1)
        state = torch.cat([cores, vec], dim=1)  # (B, n_state)
        cond_codes = self.cond_codes(cond).view(bsz, self.n_steps, 2, self.hidden).unbind(1)
        step_w = self._step_weights()
        etas = self.step_sizes.unbind(0)

        for k in range(self.n_steps):
            # embed the current weights: exact sketches U^T W V and the vectors
            core = state[:, : self.n_core].view(bsz, n_m, p, p)
            sketch = F.layer_norm((sk0 + gram_u @ core @ gram_v).flatten(2), (p * p,))
            emb = self.embed(torch.cat([sketch.flatten(1), state[:, self.n_core:]], dim=1))
            emb = emb.view(bsz, -1, self.emb_dim).transpose(0, 1)  # (nb, B, E)
            codes = self._step(step_w[k], cond_codes[k][:, 0], cond_codes[k][:, 1], emb)
            hid = F.gelu(torch.baddbmm(self.dec_hidden_b, codes, self.dec_hidden_w)).unbind(0)
            upd = torch.cat([dec(x) for x, dec in zip(hid, self.dec_out, strict=True)], dim=1)
            upd = upd.index_select(1, self.dec_perm)  # (B, n_state), packed order
            rms = ((upd.square() @ self.seg_onehot) / self.seg_len + _EPS).sqrt()  # (B, T)
            scale = (self.seg_ref / rms) @ self.seg_onehot.t()  # (B, n_state)
            state = state - etas[k] * upd * scale

        core = state[:, : self.n_core].view(bsz, n_m, p, p)
        out: dict[str, Weight] = {}
        for i, m in enumerate(self.mats):
            out[m.name] = LowRankWeight(theta0[m.name], self.left[i], core[:, i], self.right[i])
        for v, x in zip(self.vecs, state[:, self.n_core:].split([v.shape[0] for v in self.vecs],
                                                                 dim=1), strict=True):
            out[v.name] = x
        return out
