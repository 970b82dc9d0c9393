"""Writes tests/report/fixtures/root: hand-written results in the upstream schemas.

Every number below is chosen by hand (success per eval seed, lengths, losses); images are
small synthetic drawings.  Rerun after a schema change: ``python tests/report/make_fixture.py``.
The numbers are set so that, across 3 training runs per variant, claim 1 is supported, claim 3v is
not supported (tau-only is clearly better here) and claim 2 is inconclusive; claim 6's
3dda_transformer has a single run, so it cannot be tested (inconclusive).
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np

ROOT = Path(__file__).parent / "fixtures" / "root"
TASKS = ("pick_cube", "stack_cube")
EVAL_SEEDS = (0, 1, 2, 3, 4)
EPISODES = 5
MAX_KEYPOSES = 6
# success rate per eval seed, per task (5 episodes per seed: multiples of 0.2)
SUCCESS = {
    "gnfactor": {"pick_cube": [0.2, 0.4, 0.2, 0.2, 0.4], "stack_cube": [0.0, 0.2, 0.0, 0.0, 0.2]},
    "gnfactor_hypertasr": {"pick_cube": [0.6, 0.8, 0.6, 0.8, 0.6], "stack_cube": [0.4, 0.4, 0.2, 0.4, 0.4]},
    "gnfactor_hypertasr_tau": {"pick_cube": [1.0, 0.8, 1.0, 1.0, 0.8], "stack_cube": [0.6, 0.8, 0.6, 0.8, 0.8]},
    "3dda": {"pick_cube": [0.8, 0.6, 1.0, 0.8, 0.8], "stack_cube": [0.4, 0.2, 0.6, 0.4, 0.4]},
    "3dda_transformer": {"pick_cube": [0.8, 0.8, 0.8, 0.8, 0.6], "stack_cube": [0.4, 0.4, 0.4, 0.6, 0.4]},
    "3dda_hypertasr": {"pick_cube": [0.8, 0.6, 1.0, 1.0, 0.8], "stack_cube": [0.4, 0.4, 0.6, 0.2, 0.4]},
}
RUNS = {"gnfactor": (0, 1, 2), "gnfactor_hypertasr": (0, 1, 2), "gnfactor_hypertasr_tau": (0, 1, 2),
        "3dda": (0, 1, 2), "3dda_transformer": (0,), "3dda_hypertasr": (0, 1, 2)}
"""Training seeds per variant: 3 runs each, except 3dda_transformer's one (claim 6 untestable)."""
ORACLE = {"pick_cube": [1.0, 1.0, 1.0, 1.0, 1.0], "stack_cube": [1.0, 0.8, 1.0, 1.0, 0.8]}
# keyposes a successful episode uses: the baselines take one more
SUCCESS_LEN = {"gnfactor": 4, "gnfactor_hypertasr": 3, "gnfactor_hypertasr_tau": 3, "3dda": 4,
               "3dda_transformer": 4, "3dda_hypertasr": 3, "oracle": 3}
PARAMS = {"gnfactor": (120_500, 110_000), "gnfactor_hypertasr": (180_250, 170_000),
          "gnfactor_hypertasr_tau": (175_000, 165_000), "3dda": (900_000, 730_000),
          "3dda_transformer": (950_000, 780_000), "3dda_hypertasr": (1_047_255, 876_407)}
SECONDS = {"gnfactor": 150.5, "gnfactor_hypertasr": 140.25, "gnfactor_hypertasr_tau": 139.0, "3dda": 190.0,
           "3dda_transformer": 200.5, "3dda_hypertasr": 204.5}


def run_rates(rates: dict[str, list[float]], seed: int) -> dict[str, list[float]]:
    """Seed 0: ``rates``; seed 1: stack_cube 0.2 higher; seed 2: pick_cube 0.2 lower (clipped to [0, 1],
    and the eval seeds' order rotated by the seed): run means spread by about 0.1."""
    out = {}
    for t, r in rates.items():
        shift = 0.2 if (seed, t) == (1, "stack_cube") else -0.2 if (seed, t) == (2, "pick_cube") else 0.0
        out[t] = [round(min(1.0, max(0.0, x + shift)), 1) for x in np.roll(r, seed).tolist()]
    return out


def _episodes(variant: str, rates: dict[str, list[float]], train_seed) -> tuple[list[dict], dict]:
    rows, tasks = [], {}
    for t in TASKS:
        lengths, lsucc, fails = [], [], {}
        for si, s in enumerate(EVAL_SEEDS):
            n_ok = round(rates[t][si] * EPISODES)
            for e in range(EPISODES):
                ok = e < n_ok
                reason = "" if ok else ("keypose limit" if e % 2 else "planner failure")
                used = SUCCESS_LEN[variant] + (t == "stack_cube") if ok else (MAX_KEYPOSES if e % 2 else 2)
                rows.append(dict(variant=variant, train_seed="" if train_seed is None else train_seed, eval_seed=s, task=t,
                                 episode=e, seed=1000 * s + e, variation=e % 3, instruction=f"{t} {e % 3}",
                                 success=int(ok), keyposes_used=used, failure_reason=reason, detail=""))
                lengths.append(used)
                if ok:
                    lsucc.append(used)
                else:
                    fails[reason] = fails.get(reason, 0) + 1
        r = np.array(rates[t])
        tasks[t] = {"success_mean": round(float(r.mean()), 4), "success_std": round(float(r.std()), 4),
                    "success_per_seed": rates[t], "length_mean": round(float(np.mean(lengths)), 4),
                    "length_success_mean": round(float(np.mean(lsucc)), 4) if lsucc else None,
                    "episodes": EPISODES * len(EVAL_SEEDS), "failures": dict(sorted(fails.items()))}
    return rows, tasks


def _write_eval(folder: Path, variant: str, rates: dict[str, list[float]], train_seed) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    rows, tasks = _episodes(variant, rates, train_seed)
    with (folder / "episodes.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    succ = float(np.mean([tasks[t]["success_mean"] for t in TASKS]))
    length = float(np.mean([tasks[t]["length_mean"] for t in TASKS]))
    _json(folder / "metrics.json", {"variant": variant, "train_seed": train_seed, "profile": "fixture",
                                    "eval_seeds": list(EVAL_SEEDS), "episodes_per_task": EPISODES,
                                    "success": round(succ, 4), "length": round(length, 4), "tasks": tasks})


def _write_offline(folder: Path, variant: str, rates: dict[str, list[float]], seed: int) -> None:
    """Offline metrics that track closed-loop success, except that the voxel variants' stack_cube
    hit rate is inflated (a calibration below 1)."""
    tasks = {}
    for t in TASKS:
        s = float(np.mean(rates[t]))
        hit = min(1.0, 0.2 + 0.7 * s + (0.3 if variant.startswith("gnfactor") and t == "stack_cube" else 0.0))
        tasks[t] = {"hit_rate": round(hit, 4), "open_loop_success": round(0.8 * s, 4),
                    "gripper_accuracy": round(0.7 + 0.3 * s, 4), "noop_rate": round(0.3 * (1 - s), 4),
                    "pos_err_cm_median": round(6.0 - 4.0 * s, 4), "rot_err_deg_median": round(20.0 - 15.0 * s, 4)}
    _json(folder / "metrics.json", {"variant": variant, "train_seed": seed, "profile": "fixture", "tasks": tasks})


def _stage_time(runs: Path, stage: str, wall: float, cpu: float) -> None:
    """runs/timing/stages/<stage>.json, as hypertasr.stage.timed writes it."""
    _json(runs / "timing" / "stages" / f"{stage}.json", {"stage": stage, "wall_s": wall, "cpu_s": cpu})


def _json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def _scene(kp: int, task: str) -> np.ndarray:
    """A 32x32 table with a red cube (moving with the keypose) and a blue distractor."""
    img = np.zeros((32, 32, 3), np.uint8)
    img[:] = (200, 190, 170)
    img[:12] = (90, 110, 140)
    x = 6 + 5 * kp
    img[18:24, x:x + 6] = (210, 40, 40)
    img[14:19, 24:29] = (40, 60, 200) if task == "pick_cube" else (40, 170, 60)
    return img


def _blob(cx: float, cy: float, width: float) -> np.ndarray:
    yy, xx = np.mgrid[0:32, 0:32]
    return np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * width ** 2)).astype(np.float32)


def main() -> None:
    if ROOT.exists():
        shutil.rmtree(ROOT)
    runs = ROOT / "runs"
    for v, base in SUCCESS.items():
        paradigm = "voxel" if v.startswith("gnfactor") else "pointcloud"
        for seed in RUNS[v]:
            rates = run_rates(base, seed)
            name = f"{v}-{seed}"
            summary = runs / "summary" / name  # what summary@<run> copies of the train and eval outputs
            tr = summary / "train"
            losses = [round(3.0 - 0.4 * i - (0.3 if "hypertasr" in v else 0.0) * i / 4 + 0.05 * seed, 4)
                      for i in range(5)]
            _json(tr / "metrics.json", {"variant": v, "seed": seed, "paradigm": paradigm, "parameters": PARAMS[v][0],
                                        "trainable_parameters": PARAMS[v][1], "steps": 40, "profile": "fixture",
                                        "final_losses": {"total": losses[-1]}})
            live = tr / "live" / "plots" / "metrics" / "train"
            live.mkdir(parents=True, exist_ok=True)
            (live / "total.tsv").write_text("step\ttotal\n" + "".join(f"{10 * i}\t{x}\n"
                                                                      for i, x in enumerate(losses)))
            secs = SECONDS[v] + 2.0 * seed
            _json(runs / "timing" / "train" / f"{name}.json", {"s_per_1k_steps": secs, "wall_s": secs / 25})
            _write_eval(summary / "eval", v, rates, seed)
            _stage_time(runs, f"train@{name}", secs * 0.04, secs * 0.07)
            _stage_time(runs, f"eval@{name}", 30.0 + seed, 50.0 + seed)
            _write_offline(summary / "offline", v, rates, seed)
    _write_eval(runs / "oracle", "oracle", ORACLE, None)
    for t in TASKS:
        _stage_time(runs, f"demos@{t}", 12.5, 11.0)
        _stage_time(runs, f"keyposes@{t}", 6.0, 5.5)
    _stage_time(runs, "oracle", 20.0, 35.0)
    # rollouts of 3dda_hypertasr: pick_cube has both; stack_cube has no failed episode
    # (the eval stage's layout, rollouts/<task>_<kind>/frames.npy, in the rollout run's summary)
    roll = runs / "summary" / "3dda_hypertasr-0" / "eval" / "rollouts"
    for name, frames in (("pick_cube_success", [_scene(k, "pick_cube") for k in range(3)]),
                         ("pick_cube_failure", [_scene(0, "pick_cube")] * 2),
                         ("stack_cube_success", [_scene(k, "stack_cube") for k in range(4)])):
        (roll / name).mkdir(parents=True, exist_ok=True)
        np.save(roll / name / "frames.npy", np.stack(frames))
    # attention maps: HyperTASR focused on the red cube, baselines spread over the scene
    for v in ("gnfactor", "gnfactor_hypertasr", "3dda", "3dda_hypertasr"):
        for t in TASKS:
            k = 3
            rgb = np.stack([_scene(i, t) for i in range(k)])
            focused = "hypertasr" in v
            sal = np.stack([_blob(9 + 5 * i, 21, 2.5) if focused else 0.5 * _blob(16, 16, 9) + 0.3 * _blob(26, 16, 3)
                            for i in range(k)])
            out = runs / "saliency" / v
            out.mkdir(parents=True, exist_ok=True)
            np.savez(out / f"{t}.npz", rgb=rgb, saliency=sal, keypose_index=np.arange(k, dtype=np.int64),
                     instruction=np.array(f"pick up the red cube ({t})"), task=np.array(t))
    (ROOT / "dataset.md").write_text(
        "**Dataset composition (fixture).**\n\n| Task | Demos | Samples |\n|---|---|---|\n"
        "| pick_cube | 2 | 6 |\n| stack_cube | 2 | 8 |\n")


if __name__ == "__main__":
    main()
