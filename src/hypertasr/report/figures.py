"""The report's figures as PNG with fixed bytes: Agg backend, DejaVu Sans, fixed dpi and size,
no Software/date metadata.  Same data and same matplotlib give the same bytes."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hypertasr.models.variants import get_variant  # noqa: E402
from hypertasr.report.builders import PARADIGM_TITLES, PARADIGMS, std  # noqa: E402
from hypertasr.report.power import mean_halfwidth  # noqa: E402
from hypertasr.report.results import Results  # noqa: E402

DPI = 100
_RC = {"font.family": "DejaVu Sans", "font.size": 9, "axes.spines.top": False, "axes.spines.right": False,
       "axes.titlesize": 10, "figure.facecolor": "white", "savefig.facecolor": "white"}
# Blues for the voxel paradigm, oranges/reds for the point-cloud paradigm, dark = the baseline.
_PALETTE = {"voxel": ["#08306b", "#2171b5", "#4292c6", "#6baed6", "#9ecae1", "#c6dbef"],
            "pointcloud": ["#7f2704", "#d94801", "#f16913", "#fd8d3c", "#fdae6b", "#fdd0a2"]}


def variant_colors(variants: Sequence[str]) -> dict[str, str]:
    out, used = {}, {p: 0 for p in _PALETTE}
    for v in variants:
        p = get_variant(v).paradigm
        out[v] = _PALETTE[p][used[p] % len(_PALETTE[p])]
        used[p] += 1
    return out


def save_png(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return path


def success_bars(r: Results, path: str | Path) -> Path:
    """Success per task and on average, every variant; error bars: per task the std over eval seeds
    (pooled over runs), on average the 95% CI over training runs (none with one run)."""
    vs = [v for v in r.variants if r.has_eval(v)]
    colors = variant_colors(vs)
    cols = [*r.tasks, "average"]
    with plt.rc_context(_RC):
        fig, ax = plt.subplots(figsize=(12, 4.2))
        w = 0.8 / max(len(vs) + (r.oracle is not None), 1)
        x = np.arange(len(cols))
        for i, v in enumerate(vs):
            samples = [r.task_samples(v, t) for t in r.tasks] + [r.run_success(v)]
            err = [100 * std(s) for s in samples[:-1]] + [100 * np.nan_to_num(mean_halfwidth(samples[-1]))]
            ax.bar(x + (i - len(vs) / 2) * w + w / 2, [100 * s.mean() for s in samples], w,
                   yerr=err, color=colors[v], label=v, error_kw={"lw": 0.7}, capsize=1.5)
        if r.oracle is not None:
            o = [np.array(r.oracle.tasks[t].success_per_seed) for t in r.tasks]
            o.append(np.mean(o, axis=0))
            ax.scatter(x + 0.4 - w / 2, [100 * s.mean() for s in o], marker="_", s=120, color="black",
                       label="oracle", zorder=3)
        ax.set_xticks(x, [c.replace("_", "\n") for c in cols])
        ax.set_ylabel("success rate (%)")
        ax.set_ylim(0, 105)
        ax.grid(axis="y", lw=0.4, alpha=0.5)
        ax.legend(ncol=6, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 1.18), frameon=False)
        fig.tight_layout()
        return save_png(fig, path)


def training_curves(r: Results, path: str | Path, curve: str = "total") -> Path:
    """Training loss against step, one panel per paradigm (first train seed; others dashed)."""
    colors = variant_colors(r.variants)
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
        for ax, p in zip(axes, PARADIGMS, strict=True):
            for v in r.variants:
                if get_variant(v).paradigm != p:
                    continue
                for k, key in enumerate(r.runs(v)):
                    pts = r.train[key].curves.get(curve, ())
                    if pts:
                        steps, vals = zip(*pts, strict=True)
                        ax.plot(steps, vals, color=colors[v], lw=1.1, ls="-" if k == 0 else "--",
                                label=v if k == 0 else None)
            ax.set_title(PARADIGM_TITLES[p])
            ax.set_xlabel("step")
            ax.set_ylabel(f"{curve} loss")
            ax.grid(lw=0.4, alpha=0.5)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7, frameon=False)
        fig.tight_layout()
        return save_png(fig, path)


def _norm_map(m: np.ndarray) -> np.ndarray:
    """A saliency map scaled to [0, 1] by its 99th percentile (robust to a few hot pixels)."""
    hi = float(np.percentile(m, 99))
    return np.clip(m / hi, 0, 1) if hi > 0 else np.zeros_like(m)


def _overlay(ax, rgb: np.ndarray, sal: np.ndarray | None, title: str = "") -> None:
    ax.imshow(rgb if sal is None else (rgb * 0.45).astype(np.uint8), interpolation="nearest")
    if sal is not None:
        ax.imshow(_norm_map(sal), cmap="inferno", alpha=0.65, vmin=0, vmax=1, interpolation="bilinear")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=8)


def saliency_compare(maps: dict[tuple[str, str], dict], variants: Sequence[str], tasks: Sequence[str],
                     path: str | Path, keypose: int = 0) -> Path:
    """Figure 3 analogue: per task (row) the input and each variant's |d z / d rgb| at one keypose."""
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(len(tasks), 1 + len(variants), figsize=(2.1 * (1 + len(variants)),
                                                                         2.7 * len(tasks)), squeeze=False)
        for i, t in enumerate(tasks):
            first = maps[variants[0], t]
            k = min(keypose, len(first["rgb"]) - 1)
            _overlay(axes[i, 0], first["rgb"][k], None, f"{t}\n“{first['instruction']}”")
            for j, v in enumerate(variants):
                _overlay(axes[i, j + 1], maps[v, t]["rgb"][k], maps[v, t]["saliency"][k], v)
        fig.tight_layout()
        return save_png(fig, path)


def saliency_keyposes(maps: dict[tuple[str, str], dict], variants: Sequence[str], task: str,
                      path: str | Path) -> Path:
    """How the focus moves over one episode: rows = variants, columns = its keyposes."""
    k = len(maps[variants[0], task]["rgb"])
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(len(variants) + 1, k, figsize=(1.9 * k, 1.9 * (len(variants) + 1)), squeeze=False)
        for c in range(k):
            _overlay(axes[0, c], maps[variants[0], task]["rgb"][c], None, f"keypose {c}")
            for rr, v in enumerate(variants):
                _overlay(axes[rr + 1, c], maps[v, task]["rgb"][c], maps[v, task]["saliency"][c],
                         v if c == 0 else "")
        fig.suptitle(f"{task}: “{maps[variants[0], task]['instruction']}”", fontsize=9)
        fig.tight_layout()
        return save_png(fig, path)


STRIP_COLUMNS = 8
"""Keyposes per row of a rollout strip: a long episode wraps onto more rows, so each frame stays
160 px wide in the PNG (about 120 px on the report page) whatever the episode's length."""


def rollout_strip(frames: dict[str, np.ndarray | None], task: str, variant: str, path: str | Path) -> Path:
    """RGB at the keyposes of one successful and one failed episode, each wrapped onto rows of
    :data:`STRIP_COLUMNS` frames; an absent episode gets one row that says so."""
    kinds = ("success", "failure")
    n = {kind: 0 if frames.get(kind) is None else len(frames[kind]) for kind in kinds}
    cols = min(STRIP_COLUMNS, max([*n.values(), 1]))
    rows = [(kind, r) for kind in kinds for r in range(max(1, -(-n[kind] // cols)))]
    with plt.rc_context(_RC):
        fig, axes = plt.subplots(len(rows), cols, figsize=(1.6 * cols + 0.6, 1.75 * len(rows) + 0.4),
                                 squeeze=False)
        for (kind, r), row_axes in zip(rows, axes, strict=True):
            f = frames.get(kind)
            for c, ax in enumerate(row_axes):
                kp = r * cols + c
                ax.set_xticks([])
                ax.set_yticks([])
                if kp < n[kind]:
                    ax.imshow(f[kp], interpolation="nearest")
                    ax.set_title(f"{kind} · kp {kp}" if kp == 0 else f"kp {kp}", fontsize=8,
                                 color="#1a7f37" if kind == "success" else "#b42318")
                else:
                    ax.axis("off")
                    if n[kind] == 0 and c == 0:
                        ax.text(0.5, 0.5, f"no {kind}\nepisode", ha="center", va="center", fontsize=9,
                                transform=ax.transAxes)
        fig.suptitle(f"{task} ({variant})", fontsize=10)
        fig.tight_layout()
        return save_png(fig, path)
