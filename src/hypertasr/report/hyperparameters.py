"""Paper Tables 6 and 7 (hyperparameters per paradigm) from the params a run actually used."""

from __future__ import annotations

from hypertasr.config.params import Params
from hypertasr.models.variants import get_variant


def hyperparameters(params: Params) -> dict[str, dict[str, str]]:
    """Paper Tables 6 (voxel) and 7 (pointcloud) from the params actually used, keyed like
    paper_numbers.yaml's rows.  Training settings come from each paradigm's first trained variant."""
    out: dict[str, dict[str, str]] = {}
    for p in ("voxel", "pointcloud"):
        vs = [v for v in params.train_runs.variants if get_variant(v).paradigm == p]
        if not vs:
            continue
        m = params.model_config(p)
        tc = params.train_config(vs[0])
        common = {"training iterations": str(tc.steps), "image size": f"{m.image_size}x{m.image_size}x3",
                  "batch size": str(tc.batch_size), "optimizer": tc.optimizer.upper() if tc.optimizer == "lamb"
                  else tc.optimizer.capitalize(), "learning rate": f"{tc.lr:g}", "lr schedule": tc.schedule}
        if p == "voxel":
            out[p] = {**common, "input voxel size": f"{m.voxel_size}x{m.voxel_size}x{m.voxel_size}",
                      "transformer blocks": str(m.perceiver_layers), "PerceiverIO latents": str(m.perceiver_latents),
                      "language feature dim": f"{m.lang_dim} (MiniLM)",
                      "distillation weight": f"{m.distill_weight:g}"}
        else:
            ev = getattr(params, "eval", None)
            out[p] = {**common, "embedding dim": str(m.pc_dim), "diffusion timesteps": str(m.diffusion_timesteps),
                      "position:rotation loss weight": f"{m.position_l1_weight:g}:{m.rotation_l1_weight:g}",
                      "max keyposes": str(ev.max_keyposes) if ev is not None else "–",
                      "language feature dim": f"{m.lang_dim} (MiniLM)"}
        out[p].update({"hypernet update steps (K)": str(m.hypernet_steps), "hypernet rank": str(m.hypernet_rank)})
    return out
