"""Evaluation benchmarks: episodes per second of persistent pools of 1 and 2 local workers and
of 2 Ray workers (a local 2-node cluster) on the same jobs, the split of an episode's time, the
default profile's evaluation budget, and the executor's cost against the bare demo solver."""

from __future__ import annotations

import contextlib
import os
import statistics
import time
from pathlib import Path

from hypertasr.bench.timing import fmt, median
from hypertasr.config import load_params
from hypertasr.errors import InputError
from hypertasr.eval.checks import check_eval_inputs, with_eval_overrides
from hypertasr.eval.oracle import OracleFactory, load_demo_keyposes, oracle_jobs
from hypertasr.eval.policy_adapter import TrainedPolicyFactory
from hypertasr.eval.pool import WorkerPool, run_jobs
from hypertasr.eval.seeds import eval_jobs
from hypertasr.io.platform import read_stage_pins
from hypertasr.sim.make import make_env
from hypertasr.sim.solvers import run_solver

BENCH_TASKS = ("pick_cube", "stack_cube", "push_cube", "place_sphere")
PHASE_ORDER = ("render", "policy", "planning", "simulation")


def _phase_split(results) -> str:
    eps = [res for jr in results for res in jr.results]
    tot = {k: sum(r.times[k] for r in eps) for k in PHASE_ORDER}
    wall = sum(r.wall_time for r in eps)
    kps = sum(r.keyposes_used for r in eps)
    parts = ", ".join(f"{k} {tot[k] / len(eps):.3f} s ({100 * tot[k] / wall:.0f}%)" for k in PHASE_ORDER)
    return (f"{len(eps)} episodes, {kps / len(eps):.1f} keyposes/episode, {wall / len(eps):.3f} s/episode: "
            f"{parts}; other {(wall - sum(tot.values())) / len(eps):.3f} s")


POOLS = (("local", 1), ("local", 2), ("ray", 2))
"""(backend, workers) of the pools measured; Ray on a local cluster of 2 nodes x 1 CPU."""
BASE = ("local", 2)


def _alternate(opened: dict, jobs, repeats: int, times: dict, last: dict) -> None:
    """``repeats`` rounds of ``jobs`` on each pool of ``opened`` in turn (wall seconds into ``times``)."""
    for _ in range(repeats):
        for p, pool in opened.items():
            t = time.perf_counter()
            last[p] = pool.run(jobs)
            times[p].append(time.perf_counter() - t)


def bench_eval(repeats: int = 3, params_path: str = "params.yaml", run: str = "3dda_hypertasr-0",
               episodes: int | None = None) -> None:
    """Episodes per second of each pool of :data:`POOLS` on the same round of jobs: ``episodes`` per
    task of :data:`BENCH_TASKS` (default: an eval stage's episodes per task, eval seeds x
    episodes_per_task, so a round switches simulators as often per episode as a stage does).  Each
    pool opens once and warms up on one episode per task (worker processes, policy loads, the first
    simulators), then pools take turns, ``repeats`` rounds each, in two phases: local x1 against
    local x2 with no Ray cluster up (a local stage runs none, and an idle cluster's own processes
    take CPU from the pool that uses both cores), then Ray x2 against the same local x2 pool on a
    local cluster."""
    params = load_params(params_path)
    if run not in params.train_runs.runs:
        raise InputError(f"run '{run}' is not in train_runs.runs of {params_path}")
    spec = params.train_runs.runs[run]
    run_dir = Path("runs/train") / run
    tasks = [t for t in BENCH_TASKS if t in params.tasks]
    check_eval_inputs(params, run_dir, "data/language", "data/encoders", tasks)
    if episodes is None:
        episodes = len(params.eval.seeds) * params.eval.episodes_per_task
    bench_params = with_eval_overrides(params, seeds=[0], episodes_per_task=episodes)
    jobs = eval_jobs(bench_params.eval, tasks)
    warm = eval_jobs(with_eval_overrides(params, seeds=[0], episodes_per_task=1).eval, tasks)
    n = sum(len(j.episodes) for j in jobs)
    n_warm = sum(len(j.episodes) for j in warm)
    factory = TrainedPolicyFactory(bench_params, spec.variant, str(run_dir), "data/encoders", "data/language")
    unpinned = sorted(k for k, v in read_stage_pins("dvc.yaml").items() if os.environ.get(k) != v)
    pools = [p for p in POOLS if p[0] == "local" or not unpinned]
    names = {p: f"{p[0]} x{p[1]}" for p in pools}
    print(f"== eval throughput: {run}, {len(tasks)} tasks x {episodes} episodes = {n} episodes per round (eval "
          f"seed 0); pools {', '.join(names.values())} (ray: a local cluster of 2 nodes x 1 CPU) open once and "
          f"keep their workers, as a stage does; a warm-up round of 1 episode per task each, then {repeats} "
          f"rounds alternating: local x1 with local x2 (no Ray cluster up), then ray x2 with local x2")
    if unpinned:
        print(f"ray: skipped: its workers refuse a driver that is not under the stage pins (not set as in "
              f"dvc.yaml: {', '.join(unpinned)}); run `env <the pins of dvc.yaml> python -m hypertasr.bench eval`")

    times: dict[tuple, list[float]] = {p: [] for p in pools}
    base_ray: list[float] = []  # local x2's rounds beside Ray's
    start: dict[tuple, float] = {}
    last: dict = {}

    def opening(stack: contextlib.ExitStack, p: tuple) -> WorkerPool:
        t = time.perf_counter()
        pool = stack.enter_context(WorkerPool(factory, p[1], p[0]))
        pool.run(warm)
        start[p] = time.perf_counter() - t
        return pool

    with contextlib.ExitStack() as stack:
        local = {p: opening(stack, p) for p in pools if p[0] == "local"}
        _alternate(local, jobs, repeats, times, last)
        if ("ray", 2) in pools:
            from hypertasr.eval.ray_backend import local_cluster

            with contextlib.ExitStack() as ray_stack:
                ray_stack.enter_context(local_cluster(2))
                beside = {("ray", 2): opening(ray_stack, ("ray", 2)), BASE: local[BASE]}
                side = {("ray", 2): times[("ray", 2)], BASE: base_ray}
                ray_last: dict = {}
                _alternate(beside, jobs, repeats, side, ray_last)
                last[("ray", 2)] = ray_last[("ray", 2)]
    for p in pools:
        cpu = (f"; CPU {statistics.fmean(c for jr in last[p] for c in jr.cpu_times):.2f} s/episode (in the "
               f"workers)") if p in last else ""
        over = (f"; x{median(times[p]) / median(base_ray):.2f} the time of local x2 in the same phase (local "
                f"x2 there: {fmt(base_ray)})") if p[0] == "ray" else ""
        print(f"{names[p]}: {n / median(times[p]):.3f} episodes/s ({fmt(times[p])} per {n} episodes); opening "
              f"and warm-up round ({n_warm} episodes) {start[p]:.1f} s{cpu}{over}")
    load = os.getloadavg()
    pairs = [a / b for a, b in zip(times[("local", 1)], times[BASE], strict=True)]
    print(f"speed-up local 2 vs 1 workers: x{median(times[('local', 1)]) / median(times[BASE]):.2f} (round by "
          f"round: {', '.join(f'x{r:.2f}' for r in pairs)}); load average "
          f"now {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (1/5/15 min) on {os.cpu_count()} cores (other "
          f"processes slow the wall times)")
    print(f"episode time split (local x1, last round): {_phase_split(last[('local', 1)])}")

    # The default profile's budget: every training run x eval seed x task x episode, at the
    # measured 2-worker cost (this sample's tasks stand in for the suite).
    ev = params.eval
    total = len(params.train_runs.runs) * len(ev.seeds) * len(params.tasks) * ev.episodes_per_task
    # CPU seconds do not grow with other processes' load as wall seconds do: an episode's own CPU
    # time (in its worker), spread over 2 cores, and a stage's fixed start-up (the 2-worker pool's
    # opening and warm-up round less the steady cost of its episodes: processes, policy loads, first
    # simulators).
    ep_cpu = [c for jr in last[BASE] for c in jr.cpu_times]
    kps = sum(r.keyposes_used for jr in last[BASE] for r in jr.results)
    per_ep = statistics.fmean(ep_cpu)
    per_kp = sum(ep_cpu) / kps
    startup = max(0.0, start[BASE] - median(times[BASE]) * n_warm / n)
    stages = len(params.train_runs.runs)
    est = stages * startup + total * per_ep / 2
    worst = stages * startup + total * per_kp * ev.max_keyposes / 2
    print(f"budget ({params.profile}): {stages} eval stages x {len(ev.seeds)} eval seeds x {len(params.tasks)} tasks x "
          f"{ev.episodes_per_task} episodes = {total} episodes; CPU {per_ep:.2f} s/episode ({kps / len(ep_cpu):.1f} "
          f"keyposes, {per_kp:.2f} s/keypose), start-up {startup:.0f} s/stage (wall); on 2 idle cores "
          f"{est / 60:.0f} min at this policy's episode length, {worst / 60:.0f} min if every episode used "
          f"{ev.max_keyposes} keyposes (budget 90 min; measured wall here: {total * median(times[BASE]) / n / 60:.0f} min)")


def _solver_seconds(env, task: str, demos: list[dict], rebuild: bool) -> float:
    """Wall seconds of the bare solver over ``demos``' seeds; with ``rebuild``, each seed first gets
    a ``reconfigure`` reset (a rebuilt scene, as the executor's reset does)."""
    t = time.perf_counter()
    for d in demos:
        if rebuild:
            env.reset(seed=d["seed"], options={"reconfigure": True})
        run_solver(env, task, d["seed"])
    return time.perf_counter() - t


def bench_executor_vs_solver(demos: int = 3, repeats: int = 3, tasks: tuple[str, ...] | None = None) -> None:
    """Oracle replay of the first demos of each task: planning + simulation per keypose against the
    bare demo solver's seconds per keypose on the same seeds (target: within x2).  The two alternate
    ``repeats`` times (medians), so a change in the machine's load hits both alike.  The executor's
    simulation includes what the solver does not do: the scene rebuild of every reset (0.25 s) and
    the settle steps and success check after every keypose.  So the solver is also timed on a
    rebuilt scene (a ``reconfigure`` reset before each seed, as the executor's reset does): that
    second ratio compares like with like on tasks whose demos have few keyposes."""
    params = load_params()
    print(f"== executor vs bare solver: first {demos} demos per task, oracle planning+simulation per keypose "
          f"vs solver seconds per keypose (same seeds), {repeats} alternating repeats")
    ratios, rebuilt = [], []
    for task in tasks or params.tasks:
        ds = load_demo_keyposes(Path("data/keyposes") / task, Path("data/demos") / task)[:demos]
        factory = OracleFactory.of({task: ds}, params.keyposes.image_size)
        jobs = oracle_jobs({task: ds}, params.eval.max_keyposes)
        env = make_env(task)
        ex, sol, reb, ok = [], [], [], 0
        n_kp = sum(len(d["keyposes"]) for d in ds)
        for _ in range(repeats):
            res = [r for jr in run_jobs(jobs, factory, 1) for r in jr.results]
            ok = sum(r.success for r in res)
            ex.append(sum(r.times["planning"] + r.times["simulation"] for r in res) / sum(r.keyposes_used for r in res))
            sol.append(_solver_seconds(env, task, ds, rebuild=False) / n_kp)
            reb.append(_solver_seconds(env, task, ds, rebuild=True) / n_kp)
        env.close()
        r, rr = median(ex) / median(sol), median(ex) / median(reb)
        ratios.append(r)
        rebuilt.append(rr)
        print(f"{task:18s} executor {median(ex):.3f} s/keypose | solver {median(sol):.3f} s/keypose | x{r:.2f} | "
              f"solver on a rebuilt scene {median(reb):.3f} s/keypose | x{rr:.2f} | oracle {ok}/{len(ds)}")
    print(f"executor / solver per keypose: median x{median(ratios):.2f}, max x{max(ratios):.2f}; against the solver "
          f"on a rebuilt scene: median x{median(rebuilt):.2f}, max x{max(rebuilt):.2f} (target <= x2)")


def maniskill_voxel_filter(points, size: float):
    """The obstacle cloud's voxel filter before ``first_per_voxel``: ``np.unique(axis=0)`` on the
    rows of voxel indices, keeping the first point of each voxel in order."""
    import numpy as np

    _, first = np.unique(np.floor(points / size).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]


def maniskill_front_picture(u, camera: str) -> tuple[dict, dict]:
    """``camera``'s picture before ``front_picture``: through ``BaseEnv.get_obs`` in "rgbd" mode
    (every sensor rendered), with a second read of the texture for the segmentation."""
    mode, u._obs_mode = u._obs_mode, "rgbd"
    try:
        obs = u.get_obs()
    finally:
        u._obs_mode = mode
    cam = dict(obs["sensor_data"][camera])
    cam["segmentation"] = u.scene.sensors[camera].get_obs(rgb=False, depth=False, position=False,
                                                          segmentation=True)["segmentation"]
    return cam, obs["sensor_param"][camera]


@contextlib.contextmanager
def _maniskill_paths():
    """The eval env as it was before its shortcuts: every control step through ManiSkill's
    ``BaseEnv.step`` (info, observation and reward after the physics), every picture through
    ``maniskill_front_picture``, the obstacle cloud's voxel filter by ``maniskill_voxel_filter``,
    and no frozen heap for ManiSkill's per-reset ``gc.collect``."""
    import gc

    import numpy as np

    from hypertasr.eval import maniskill_env, runner

    def full_step(self, arm_qpos):
        grip = 1.0 if self._gripper_open else self.closed_command
        self.env.step(np.hstack([np.asarray(arm_qpos, dtype=np.float64)[:7], grip]))

    saved = (maniskill_env.ManiSkillEvalEnv._step, maniskill_env.first_per_voxel, maniskill_env.front_picture,
             runner.gc)
    maniskill_env.ManiSkillEvalEnv._step = full_step
    maniskill_env.first_per_voxel = maniskill_voxel_filter
    maniskill_env.front_picture = maniskill_front_picture
    runner.gc = type("NoFreeze", (), {"freeze": staticmethod(lambda: None)})
    gc.unfreeze()
    try:
        yield
    finally:
        (maniskill_env.ManiSkillEvalEnv._step, maniskill_env.first_per_voxel, maniskill_env.front_picture,
         runner.gc) = saved


def bench_env_shortcuts(demos: int = 4, repeats: int = 3, run: str | None = None,
                        params_path: str = "params.yaml",
                        tasks: tuple[str, ...] = ("pick_cube", "stack_cube", "place_sphere")) -> None:
    """The eval env's shortcuts (``ManiSkillEvalEnv._step``, ``front_picture``, ``first_per_voxel``,
    the worker's ``gc.freeze``) against ManiSkill's own paths, side by side in this process: the same episodes
    (the oracle on the first ``demos`` demos of each task, or the trained ``run`` on their seeds),
    one fresh worker per round, the two alternating ``repeats`` times.  It checks that both give
    the same episode records and rollouts to the byte, and prints the medians of wall seconds per
    episode and of each phase."""
    from hypertasr.eval.records import EPISODE_COLUMNS, csv_text, episode_rows
    from hypertasr.eval.runner import EpisodeSpec, Job, Worker

    params = load_params(params_path)
    ds = {t: load_demo_keyposes(Path("data/keyposes") / t, Path("data/demos") / t)[:demos] for t in tasks}
    if run is None:
        factory = OracleFactory.of(ds, params.keyposes.image_size)
        jobs = oracle_jobs(ds, params.eval.max_keyposes)
        what = f"the oracle on the first {demos} demos of {', '.join(tasks)}"
    else:
        if run not in params.train_runs.runs:
            raise InputError(f"run '{run}' is not in train_runs.runs of {params_path}")
        spec = params.train_runs.runs[run]
        check_eval_inputs(params, Path("runs/train") / run, "data/language", "data/encoders", list(tasks))
        factory = TrainedPolicyFactory(params, spec.variant, str(Path("runs/train") / run), "data/encoders",
                                       "data/language")
        jobs = [Job(t, 0, tuple(EpisodeSpec(i, int(d["seed"]), params.eval.max_keyposes)
                                for i, d in enumerate(ds[t]))) for t in tasks]
        what = f"{run} on the seeds of the first {demos} demos of {', '.join(tasks)}"
    print(f"== eval env shortcuts vs ManiSkill's paths: {what}; a fresh worker per round, {repeats} alternating "
          f"rounds each")
    walls: dict[str, list[float]] = {"maniskill": [], "shortcuts": []}
    phases: dict[str, dict[str, list[float]]] = {k: {p: [] for p in PHASE_ORDER} for k in walls}
    out: dict[str, tuple] = {}
    for _ in range(repeats):
        for mode in walls:
            with _maniskill_paths() if mode == "maniskill" else contextlib.nullcontext():
                w = Worker(factory)
                try:
                    w.run(Job(tasks[0], 0, jobs[0].episodes[:1]))  # warm-up: the renderer's first picture
                    t = time.perf_counter()
                    res = [w.run(j) for j in jobs]
                    wall = time.perf_counter() - t
                finally:
                    w.close()
            eps = [r for jr in res for r in jr.results]
            walls[mode].append(wall / len(eps))
            for p in PHASE_ORDER:
                phases[mode][p].append(sum(r.times[p] for r in eps) / len(eps))
            rollouts = [(jr.first_success or jr.first_failure)[1] for jr in res]
            out[mode] = (csv_text(EPISODE_COLUMNS, episode_rows(res, "bench", None)), rollouts)
    same = out["maniskill"][0] == out["shortcuts"][0] and all(
        a.frames.tobytes() == b.frames.tobytes() and a.keyposes.tobytes() == b.keyposes.tobytes()
        for a, b in zip(out["maniskill"][1], out["shortcuts"][1], strict=True))
    for mode in walls:
        split = ", ".join(f"{p} {median(phases[mode][p]):.3f}" for p in PHASE_ORDER)
        print(f"{mode:10s} {median(walls[mode]):.3f} s/episode ({fmt(walls[mode])}); medians per episode: {split} s")
    print(f"shortcuts: x{median(walls['maniskill']) / median(walls['shortcuts']):.2f} the episodes per second of "
          f"ManiSkill's paths; episode records and rollouts {'identical' if same else 'DIFFERENT'}")
    if not same:
        raise RuntimeError("the eval env's shortcuts changed an episode: see the records above")
