"""Data-stage benchmarks: demo and render throughput, recording overhead, stage wall times."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from mani_skill.utils.wrappers.record import RecordEpisode

from hypertasr.bench.timing import fmt, median, timed
from hypertasr.config import DemoParams
from hypertasr.data.demos import generate_demos, record_demos
from hypertasr.data.keyposes import FrameRenderer
from hypertasr.data.trajectories import read_episodes
from hypertasr.io.jsonfile import read_json
from hypertasr.sim.make import make_env
from hypertasr.sim.registry import TASK_NAMES
from hypertasr.sim.solvers import run_solver

BENCH_TASKS = ("pick_cube", "stack_cube", "push_cube")
ROOT = Path(__file__).resolve().parents[3]


def _solve_all(env, task: str, seeds: list[int]) -> None:
    for s in seeds:
        run_solver(env, task, s)


def _render_all(renderer, frames: list[dict]) -> None:
    for f in frames:
        renderer.render(f)


def bench_throughput(repeats: int = 3, demos: int = 6) -> None:
    """Bare solver vs the demos stage's recording loop, side by side in one process."""
    params = replace(DemoParams(), per_task=demos, max_attempts=demos * 3)
    print(f"== demo throughput: {demos} demos x {BENCH_TASKS}, {repeats} alternating repeats")
    ratios = []
    for task in BENCH_TASKS:
        bare_env = make_env(task)
        tmp = Path(tempfile.mkdtemp())
        rec_env = RecordEpisode(make_env(task), str(tmp), trajectory_name="t", save_video=False,
                                save_on_reset=False, record_env_state=True)
        seeds = list(range(params.seed_start, params.seed_start + demos))
        bare, rec = [], []
        for _ in range(repeats):
            bare.append(timed(_solve_all, bare_env, task, seeds))
            rec.append(timed(record_demos, rec_env, task, params))
        r = median(rec) / median(bare)
        ratios.append(r)
        print(f"{task}: bare {fmt(bare)} | recorded {fmt(rec)} | "
              f"{demos / median(rec):.2f} demos/s recorded | overhead x{r:.3f}")
        rec_env.close()
        bare_env.close()
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"recording overhead (recorded / bare time), median over tasks: x{median(ratios):.3f} "
          f"(target <= x1.15)")

    print("== keyframe rendering")
    with tempfile.TemporaryDirectory() as d:
        generate_demos("stack_cube", replace(params, per_task=2, max_attempts=10), Path(d) / "demos")
        meta = read_json(Path(d) / "demos" / "episodes.json")["episodes"]
        eps = read_episodes(Path(d) / "demos" / "trajectory.h5", len(meta))
        for size in (64, 128):
            r = FrameRenderer("stack_cube", size)
            r.reset(meta[0]["seed"])
            frames = [eps[0].state_at(t) for t in range(0, eps[0].num_frames, 10)]
            times = [timed(_render_all, r, frames) for _ in range(repeats)]
            print(f"{size}x{size}: {len(frames) / median(times):.1f} frames/s ({fmt(times)} for {len(frames)} frames)")
            r.close()


def bench_solver_rates(seeds: int = 50) -> None:
    """Solver success over ``seeds`` demo seeds per task (target >= 90%)."""
    start = DemoParams().seed_start
    print(f"== solver success over {seeds} seeds per task (seeds {start}..{start + seeds - 1})")
    for task in TASK_NAMES:
        env = make_env(task)
        reasons: dict[str, int] = {}
        ok = 0
        t0 = time.perf_counter()
        for s in range(start, start + seeds):
            r = run_solver(env, task, s)
            ok += r.success
            if not r.success:
                reasons[r.reason] = reasons.get(r.reason, 0) + 1
        t = time.perf_counter() - t0
        print(f"{task:18s} {ok}/{seeds} = {100 * ok / seeds:.0f}%  {t / seeds:.2f} s/seed  failures {reasons}")
        env.close()


def _scratch_repo() -> Path:
    work = Path(tempfile.mkdtemp(prefix="hypertasr-bench-"))
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, check=True).stdout.decode().split("\0")
    for f in filter(None, files):
        if f != "dvc.lock" and (ROOT / f).is_file():
            (work / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / f, work / f)
    git = ["git", "-c", "user.email=b@example.invalid", "-c", "user.name=bench"]
    subprocess.run(["git", "init", "-q"], cwd=work, check=True)
    subprocess.run([*git, "add", "-A"], cwd=work, check=True)
    subprocess.run([*git, "commit", "-qm", "bench"], cwd=work, check=True)
    return work


def bench_stages(repeats: int = 3) -> None:
    """Wall time of the data stages per profile, and of a no-op `dvc repro`."""
    env = dict(os.environ, PATH=str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"])
    data_stages = ["dataset"]  # repro of `dataset` runs every demos@ and keyposes@ stage upstream
    for profile in ("toy", "default"):
        work = _scratch_repo()
        subprocess.run([sys.executable, "-m", "hypertasr", "profile", profile], cwd=work, check=True, env=env)
        cmd = ["dvc", "repro", *data_stages]
        quiet = dict(cwd=work, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t = timed(subprocess.run, cmd, **quiet)
        noop = [timed(subprocess.run, cmd, **quiet) for _ in range(repeats)]
        print(f"{profile}: data stages {t:.1f} s ({t / 60:.2f} min); no-op dvc repro {fmt(noop)}")
        shutil.rmtree(work, ignore_errors=True)
