"""Training-step benchmark of every trained variant at the real configuration.

``python -m hypertasr.bench models [--repeats 5] [--threads 1] [--set model.voxel_size=20 ...]``

For each variant of ``params.train_runs.variants`` this builds exactly what the
``train@<variant>-<seed>`` stage trains: ``params.model_config()``, the frozen
``ResNetBackbone(params.backbone)`` (randomly initialised: the same cost as the
pretrained one), ``params.train_config(variant)``'s optimiser and schedule, and
``hypertasr.train.loop.update_step`` (loss, backward, grad clip, optimiser step)
followed by the scheduler step, with torch's deterministic algorithms on and
``torch.set_num_threads`` pinned, as ``train()`` does.

Every variant lives in its own fresh (spawned) worker process, so its peak
resident set size (``resource.getrusage(RUSAGE_SELF).ru_maxrss``) is its own:
weights, optimiser state, activations and batch, plus the interpreter, torch and
the library (reported separately as the RSS after imports).  ``tracemalloc`` is
not used: it only sees Python's allocator, not torch's CPU tensor memory.

The parent steps the workers one at a time, in interleaved rounds (one step of
every variant per round, the order rotated each round), so a burst of load from
other processes hits all variants alike; only one worker computes at any time.
Per variant it reports the median over the timed rounds (after warm-up rounds)
of the wall time per step, split into batch preparation (per-step reseeding,
batch, augmentation, as the loop does) and update, plus the process CPU time.

The batch is made of real keypose samples (``KeyposeDataset``, as the train
stage builds it) when ``data/keyposes/<task>/`` exist for every task and the
language table and progress encoder are there; otherwise a synthetic batch with
the contract's keys and shapes (docs/contracts.md).  Every model op has static
shapes (invalid points are masked, not dropped), so the update cost does not
depend on the batch's content.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import multiprocessing as mp
import os
import resource
import statistics
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import torch
import yaml

from hypertasr.config import Params, ParamsError, from_dict, load_params
from hypertasr.data.augment import augment_scene
from hypertasr.data.dataset import build_dataset
from hypertasr.encoders.backbone import ResNetBackbone
from hypertasr.encoders.vae import load_progress_encoder
from hypertasr.geometry import quat_canonical
from hypertasr.io.fingerprint import param_counts
from hypertasr.models.builder import build_policy
from hypertasr.models.variants import get_variant
from hypertasr.seeding import make_generator, seed_globals, seeded
from hypertasr.train.loop import collate, update_step
from hypertasr.train.optim import build_optimizer, build_scheduler
from hypertasr.train.sampling import BatchOrder

BASELINE = {"voxel": "gnfactor", "pointcloud": "3dda"}
"""The baseline each paradigm's variants are compared with."""
TARGET_HOURS = 3.0
"""Budget for training every variant (all seeds) at ``train.steps`` on the 2-core machine."""
KEYPOSES_ROOT = Path("data/keyposes")
LANGUAGE_DIR = Path("data/language")
ENCODERS_ROOT = Path("data/encoders")


# --------------------------------------------------------------------------- params
def parse_value(text: str) -> Any:
    """A ``--set`` value: YAML scalar or list (``20``, ``0.5``, ``adam``, ``[1, 2]``)."""
    return yaml.safe_load(text)


def load_bench_params(path: str | Path = "params.yaml", overrides: Sequence[str] = ()):
    """``load_params(path)`` with ``key.sub=value`` overrides applied before validation
    (the file itself is not touched)."""
    if not overrides:
        return load_params(path)
    data = yaml.safe_load(Path(path).read_text()) or {}
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ParamsError(f"--set expects key=value, got {item!r}")
        node = data
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ParamsError(f"--set {key}: '{p}' is not a mapping")
        node[parts[-1]] = parse_value(raw)
    return from_dict(Params, data)


# --------------------------------------------------------------------------- batches
def _look_at(eye, target):
    """World -> camera 4x4 (OpenCV: x right, y down, z forward)."""
    z = target - eye
    z = z / z.norm()
    x = torch.linalg.cross(z, torch.tensor([0.0, 0.0, 1.0]))
    x = x / x.norm()
    y = torch.linalg.cross(z, x)
    rot = torch.stack([x, y, z])
    ext = torch.eye(4)
    ext[:3, :3] = rot
    ext[:3, 3] = -rot @ eye
    return ext


def _unit_quats(n: int, g) -> Any:
    return quat_canonical(torch.randn(n, 4, generator=g))


def synthetic_batch(mcfg, batch_size: int, lang_len: int, num_tasks: int, seed: int = 0) -> dict:
    """A batch with the keys, shapes and dtypes of docs/contracts.md: a front camera looking
    down at a table plane (z = 0.05) with one raised box per sample, so depth, points,
    ``valid`` and the camera agree; ``lang_len`` padded tokens of which about a third are real."""
    g = torch.Generator().manual_seed(seed)
    b, hw = batch_size, mcfg.image_size
    lo = torch.tensor(mcfg.scene_bounds[:3], dtype=torch.float32)
    hi = torch.tensor(mcfg.scene_bounds[3:], dtype=torch.float32)
    centre = (lo + hi) / 2
    eye = centre + torch.tensor([1.0, 0.0, 0.5])
    ext = _look_at(eye, centre - torch.tensor([0.0, 0.0, 0.3]))
    f = float(hw)
    k = torch.tensor([[f, 0.0, hw / 2], [0.0, f, hw / 2], [0.0, 0.0, 1.0]])
    v, u = torch.meshgrid(torch.arange(hw) + 0.5, torch.arange(hw) + 0.5, indexing="ij")
    d = (torch.stack([u, v, torch.ones_like(u)], -1) @ torch.linalg.inv(k).T) @ ext[:3, :3]
    depth = ((0.05 - eye[2]) / d[..., 2]).expand(b, hw, hw).clone()  # unit camera-z rays onto the plane
    box = (torch.rand(b, 2, generator=g) * 0.5 + 0.25) * hw
    r, c = torch.arange(hw).view(1, hw, 1), torch.arange(hw).view(1, 1, hw)
    inside = ((r - box[:, 0, None, None]).abs() < hw / 10) & ((c - box[:, 1, None, None]).abs() < hw / 10)
    depth = torch.where(inside, depth * 0.95, depth)
    pts = eye + depth[..., None] * d
    valid = ((pts >= lo) & (pts <= hi)).all(-1) & (depth > 0)
    pts = torch.where(valid[..., None], pts, torch.zeros(()))
    depth = torch.where(valid, depth, torch.zeros(()))
    lang_mask = torch.zeros(b, lang_len, dtype=torch.bool)
    n_real = torch.randint(max(2, lang_len // 4), max(3, lang_len // 2) + 1, (b,), generator=g)
    lang_mask[torch.arange(lang_len)[None, :] < n_real[:, None]] = True
    lang_tokens = torch.randn(b, lang_len, mcfg.lang_dim, generator=g) * lang_mask[..., None]
    return {
        "rgb": torch.rand(b, 3, hw, hw, generator=g),
        "depth": depth[:, None].contiguous(),
        "points": pts.permute(0, 3, 1, 2).contiguous(),
        "valid": valid[:, None].contiguous(),
        "intrinsics": k.expand(b, 3, 3).clone(),
        "extrinsics": ext.expand(b, 4, 4).clone(),
        "gripper_pose": torch.cat([lo + (hi - lo) * torch.rand(b, 3, generator=g), _unit_quats(b, g)], -1),
        "gripper_open": (torch.rand(b, 1, generator=g) > 0.5).float(),
        "lang_tokens": lang_tokens,
        "lang_mask": lang_mask,
        "lang_emb": torch.nn.functional.normalize(torch.randn(b, mcfg.lang_dim, generator=g), dim=-1),
        "psi": torch.randn(b, mcfg.psi_dim, generator=g),
        "target_pos": lo + (hi - lo) * torch.rand(b, 3, generator=g),
        "target_quat": _unit_quats(b, g),
        "target_open": (torch.rand(b, 1, generator=g) > 0.5).float(),
        "target_ignore_collision": (torch.rand(b, 1, generator=g) > 0.5).float(),
        "task_index": torch.randint(0, num_tasks, (b,), generator=g),
        "progress": torch.randint(0, mcfg.progress_steps, (b,), generator=g),
    }


def real_data_missing(params, keyposes_root: Path | None = None, language_dir: Path | None = None,
                      encoders_root: Path | None = None) -> str | None:
    """Why the real-keypose batch cannot be built (None when it can)."""
    keyposes_root = Path(keyposes_root or KEYPOSES_ROOT)
    language_dir = Path(language_dir or LANGUAGE_DIR)
    encoders_root = Path(encoders_root or ENCODERS_ROOT)
    missing = [t for t in params.tasks if not (keyposes_root / t / "meta.json").is_file()]
    if missing:
        return f"no {keyposes_root}/<task>/ for {', '.join(missing)}"
    if not (language_dir / "index.json").is_file():
        return f"no language table {language_dir}/ (language stage not run)"
    if not (encoders_root / "progress_encoder" / "model" / "config.json").is_file():
        return f"no progress encoder {encoders_root}/progress_encoder/model/ (progress_encoder stage not run)"
    return None


def batch_source(params, mcfg, batch_size: int, seed: int, backbone: torch.nn.Module | None = None,
                 paradigm: str | None = None) -> tuple[str, Callable[[int], dict]]:
    """(description, ``batch(step)``): what the loop feeds ``update_step`` at ``step``, i.e. the
    collated samples of ``BatchOrder`` (or the synthetic batch) after the scene augmentation; given
    the frozen ``backbone``, with its features precomputed, as the train stage does."""
    why = real_data_missing(params)
    if why is None:
        progress = load_progress_encoder(ENCODERS_ROOT / "progress_encoder" / "model")
        ds = build_dataset(params, progress, KEYPOSES_ROOT, LANGUAGE_DIR, backbone=backbone, paradigm=paradigm)
        order = BatchOrder(len(ds), batch_size, seed)
        desc = f"keyposes ({len(ds)} samples of {len(params.tasks)} tasks, KeyposeDataset)"

        def fetch(step: int) -> dict:
            return collate(ds, order.indices(step))
    else:
        fixed = synthetic_batch(mcfg, batch_size, params.language.max_length, len(params.tasks), seed)
        if backbone is not None:
            with torch.no_grad():
                fixed["backbone_features"] = backbone(fixed["rgb"])
        desc = f"synthetic, contract keys/shapes ({why})"

        def fetch(step: int) -> dict:
            return fixed

    shift, yaw = params.train_augment_shift, params.train_augment_yaw_deg
    augment = (functools.partial(augment_scene, max_shift=shift, max_yaw_deg=yaw,
                                 scene_bounds=tuple(params.scene_bounds)) if shift or yaw else None)
    if augment is not None:
        desc += f", scene augmentation {shift:g} m, {yaw:g} deg"

    def batch(step: int) -> dict:
        b = fetch(step)
        return augment(b, make_generator(seed, step, "augment")) if augment is not None else b

    return desc, batch


# --------------------------------------------------------------------------- worker
def _maxrss_mib() -> float:
    """Peak RSS of this process so far, MiB (Linux reports KiB, macOS bytes)."""
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / (1024 * 1024) if sys.platform == "darwin" else r / 1024


def _worker(conn, variant: str, params_path: str, overrides: list[str], threads: int, seed: int) -> None:
    """One variant in a fresh process: build it, then run one training step per "step" message."""
    try:
        torch.set_num_threads(threads)
        torch.use_deterministic_algorithms(True)  # as train() runs every step
        rss_import = _maxrss_mib()
        params = load_bench_params(params_path, overrides)
        cfg = params.train_config(variant)
        spec = get_variant(variant)
        mcfg = params.model_config(spec.paradigm)
        with seeded(params.seed, "bench-backbone"):
            backbone = ResNetBackbone(params.backbone).freeze()  # what load_encoder hands the train stage
        source, batch = batch_source(params, mcfg, cfg.batch_size, seed, backbone if spec.uses_backbone else None,
                                     spec.paradigm)
        torch.manual_seed(seed)
        policy = build_policy(spec, mcfg, backbone=backbone)
        optimizer = build_optimizer([p for p in policy.parameters() if p.requires_grad], cfg)
        scheduler = build_scheduler(optimizer, cfg)
        policy.train()
        total, trainable = param_counts(policy)
        conn.send({"ok": True, "params": total, "trainable": trainable, "rss_import": rss_import,
                   "source": source, "threads": torch.get_num_threads(), "optimizer": cfg.optimizer,
                   "lr": cfg.lr, "steps": cfg.steps, "batch_size": cfg.batch_size})
        step = 0
        while True:
            cmd = conn.recv()
            if cmd != "step":
                break
            w0, c0 = time.perf_counter(), time.process_time()
            seed_globals(seed, step)
            b = batch(step)
            w1 = time.perf_counter()
            losses = update_step(policy, optimizer, b, cfg.grad_clip)
            scheduler.step()
            w2, c2 = time.perf_counter(), time.process_time()
            step += 1
            conn.send({"ok": True, "data": w1 - w0, "update": w2 - w1, "cpu": c2 - c0,
                       "loss": losses["total"]})
        conn.send({"ok": True, "maxrss": _maxrss_mib()})
    except BaseException:  # reported by the parent, which goes on with the other variants
        conn.send({"ok": False, "error": traceback.format_exc()})
    finally:
        conn.close()


class _Worker:
    def __init__(self, ctx, variant: str, params_path: str, overrides: list[str], threads: int, seed: int):
        self.variant = variant
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker, args=(child, variant, params_path, list(overrides), threads, seed),
                                name=f"bench-{variant}", daemon=True)
        self.proc.start()
        child.close()
        self.info: dict[str, Any] = {}
        self.data: list[float] = []
        self.update: list[float] = []
        self.cpu: list[float] = []
        self.error: str | None = None

    def recv(self, timeout: float) -> dict | None:
        if self.error is not None:
            return None
        if not self.conn.poll(timeout):
            self.error = f"no answer within {timeout:.0f} s"
            return None
        try:
            msg = self.conn.recv()
        except EOFError:
            self.error = f"worker exited (code {self.proc.exitcode})"
            return None
        if not msg.get("ok"):
            self.error = msg.get("error", "unknown error")
            return None
        return msg

    def step(self, timeout: float, record: bool) -> None:
        if self.error is not None:
            return
        self.conn.send("step")
        msg = self.recv(timeout)
        if msg is not None and record:
            self.data.append(msg["data"])
            self.update.append(msg["update"])
            self.cpu.append(msg["cpu"])

    def finish(self, timeout: float) -> None:
        if self.error is None:
            self.conn.send("stop")
            msg = self.recv(timeout)
            if msg is not None:
                self.info["maxrss"] = msg["maxrss"]
        self.proc.join(timeout=30)
        if self.proc.is_alive():
            self.proc.kill()  # only our own worker
            self.proc.join()


# --------------------------------------------------------------------------- the benchmark
@dataclasses.dataclass
class Row:
    variant: str
    paradigm: str
    optimizer: str
    steps: int
    s_per_step: float
    """Median over timed rounds of wall seconds per step (batch + update)."""
    update_s: float
    data_s: float
    cpu_s: float
    spread: tuple[float, float]
    params: int
    trainable: int
    rss_import: float
    maxrss: float
    totals: list[float] = dataclasses.field(default_factory=list, repr=False)
    cpus: list[float] = dataclasses.field(default_factory=list, repr=False)
    ratio: float | None = None
    """Median over rounds of this variant's wall time over its baseline's in the same round."""
    cpu_ratio: float | None = None
    """The same for process CPU time (less sensitive to other processes' load)."""


def run_bench(repeats: int = 5, threads: int | None = None, params_path: str | Path = "params.yaml",
              overrides: Sequence[str] = (), warmup: int = 2, variants: Sequence[str] | None = None,
              step_timeout: float = 300.0) -> dict[str, Any]:
    """Time every variant side by side; returns the rows and the run's settings."""
    params = load_bench_params(params_path, overrides)
    names = list(variants or params.train_runs.variants)
    threads = threads or params.train.num_threads
    seed = params.train_runs.pairs[0][1]
    ctx = mp.get_context("spawn")  # a fresh interpreter per variant: its own peak RSS
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    workers = [_Worker(ctx, n, str(params_path), list(overrides), threads, seed) for n in names]
    for w in workers:  # build concurrently (untimed); every worker is idle before the first step
        msg = w.recv(step_timeout)
        if msg is not None:
            w.info.update(msg)
    live = [w for w in workers if w.error is None]
    for r in range(warmup + repeats):
        k = r % max(1, len(live))
        for w in live[k:] + live[:k]:  # rotate the order each round
            w.step(step_timeout, record=r >= warmup)
    for w in workers:
        w.finish(step_timeout)
    load1 = os.getloadavg()

    rows: dict[str, Row] = {}
    errors: dict[str, str] = {}
    for w in workers:
        if w.error is not None or not w.update:
            errors[w.variant] = w.error or "no timed step"
            continue
        total = [d + u for d, u in zip(w.data, w.update, strict=True)]
        rows[w.variant] = Row(
            variant=w.variant, paradigm=get_variant(w.variant).paradigm, optimizer=w.info["optimizer"],
            steps=w.info["steps"], s_per_step=statistics.median(total), update_s=statistics.median(w.update),
            data_s=statistics.median(w.data), cpu_s=statistics.median(w.cpu), spread=(min(total), max(total)),
            params=w.info["params"], trainable=w.info["trainable"], rss_import=w.info["rss_import"],
            maxrss=w.info.get("maxrss", math.nan), totals=total, cpus=list(w.cpu))
    for row in rows.values():
        base = rows.get(BASELINE[row.paradigm])
        if base is not None and base is not row and len(base.totals) == len(row.totals):
            # paired by round: both steps ran within one round, seconds apart
            row.ratio = statistics.median(a / b for a, b in zip(row.totals, base.totals, strict=True))
            row.cpu_ratio = statistics.median(a / b for a, b in zip(row.cpus, base.cpus, strict=True))
    first = next((w.info for w in workers if w.info), {})
    mcfg = params.model_config("voxel")
    sizes = sorted({params.image_size(p) for p in ("voxel", "pointcloud")})
    return {"rows": rows, "errors": errors, "params": params, "threads": threads, "repeats": repeats,
            "warmup": warmup, "runs": {v: len(params.train_runs.seeds(v)) for v in params.train_runs.variants}, "source": first.get("source", "?"),
            "batch_size": params.train.batch_size, "image_size": "/".join(map(str, sizes)), "voxel_size": mcfg.voxel_size,
            "overrides": list(overrides), "load": (load0, load1), "wall": time.perf_counter() - t0,
            "torch_threads": first.get("threads")}


def _m(n: int) -> str:
    return f"{n / 1e6:.3f}M"


def format_report(res: dict[str, Any]) -> str:
    rows: dict[str, Row] = res["rows"]
    p = res["params"]
    lines = [
        f"== models: one training step per variant (profile {p.profile}"
        + (f", --set {' '.join(res['overrides'])}" if res["overrides"] else "") + ")",
        f"threads={res['threads']} (torch reports {res['torch_threads']}) batch={res['batch_size']} "
        f"image={res['image_size']} voxel_size={res['voxel_size']} train.steps={p.train.steps} "
        f"runs={sum(res['runs'].values())} | {res['warmup']} warm-up + {res['repeats']} timed interleaved rounds, "
        f"median | load avg {res['load'][0][0]:.2f} -> {res['load'][1][0]:.2f} | bench wall {res['wall']:.0f} s",
        f"batch: {res['source']}",
        "vs baseline: median over rounds of the per-round ratio (wall / CPU time) to the paradigm's "
        "baseline; projected h: wall s/step x steps x seeds",
        "memory: peak RSS of the variant's own fresh process (getrusage RUSAGE_SELF ru_maxrss); "
        "'over import' subtracts the RSS after importing torch and hypertasr",
        "",
        "| variant | optimizer | s / 1k steps | min-max | update s/1k | batch s/1k | CPU s/1k | params total "
        "| trainable | peak RSS MiB | over import MiB | wall / CPU vs baseline | projected h |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    total_h = 0.0
    for r in rows.values():
        hours = r.s_per_step * r.steps * res["runs"].get(r.variant, 1) / 3600
        total_h += hours
        base = BASELINE[r.paradigm]
        ratio = (f"{r.ratio:.2f} / {r.cpu_ratio:.2f} (vs {base})" if r.ratio is not None
                 else "baseline" if base == r.variant else f"- ({base} not timed)")
        lines.append(
            f"| {r.variant} | {r.optimizer} | {1000 * r.s_per_step:.0f} | {1000 * r.spread[0]:.0f}-"
            f"{1000 * r.spread[1]:.0f} | {1000 * r.update_s:.0f} | {1000 * r.data_s:.1f} | {1000 * r.cpu_s:.0f} "
            f"| {_m(r.params)} | {_m(r.trainable)} | {r.maxrss:.0f} | {r.maxrss - r.rss_import:.0f} | {ratio} "
            f"| {hours:.2f} |")
    for name, err in res["errors"].items():
        lines.append(f"| {name} | FAILED: {err.strip().splitlines()[-1]} |")
    verdict = "fits" if total_h <= TARGET_HOURS else "EXCEEDS"
    cpu_h = sum(r.cpu_s * r.steps * res["runs"].get(r.variant, 1) for r in rows.values()) / 3600
    n_runs = sum(res["runs"].get(r.variant, 1) for r in rows.values())
    lines += [
        "",
        f"projected training of {len(rows)} variants, {n_runs} runs (train_runs.runs), at their train steps "
        f"(train.steps={p.train.steps}), one run after another at {res['threads']} thread(s): "
        f"{total_h:.2f} h wall ({cpu_h:.2f} h by CPU time) -> {verdict} the {TARGET_HOURS:g} h target",
        "(update_step + scheduler + per-step batch only; checkpoints, logging and start-up excluded)",
    ]
    return "\n".join(lines)


def bench_models(repeats: int = 5, threads: int | None = None, params_path: str | Path = "params.yaml",
                 overrides: Sequence[str] = (), warmup: int = 2) -> dict[str, Any]:
    """Run the benchmark and print its table; returns the raw results."""
    res = run_bench(repeats=repeats, threads=threads, params_path=params_path, overrides=overrides,
                    warmup=warmup)
    print(format_report(res), flush=True)
    for name, err in res["errors"].items():
        print(f"\n{name} failed:\n{err}", file=sys.stderr)
    return res


__all__ = ["BASELINE", "Row", "batch_source", "bench_models", "format_report", "load_bench_params",
           "real_data_missing", "run_bench", "synthetic_batch"]
