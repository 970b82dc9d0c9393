"""Evaluation benchmarks: episodes per second at 1 and 2 workers, the split of an episode's
time, the default profile's evaluation budget, and the executor's cost against the bare
demo solver."""

from __future__ import annotations

import os
import resource
import statistics
import time
from pathlib import Path

from hypertasr.bench.timing import fmt, median
from hypertasr.config import load_params
from hypertasr.eval.checks import check_eval_inputs, with_eval_overrides
from hypertasr.eval.oracle import OracleFactory, load_demo_keyposes, oracle_jobs
from hypertasr.eval.policy_adapter import TrainedPolicyFactory
from hypertasr.eval.runner import run_jobs
from hypertasr.eval.seeds import eval_jobs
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


def bench_eval(repeats: int = 3, params_path: str = "params.yaml", variant: str = "3dda_hypertasr",
               train_seed: int = 0, episodes: int = 2) -> None:
    params = load_params(params_path)
    run_dir = Path("runs/train") / f"{variant}-{train_seed}"
    tasks = [t for t in BENCH_TASKS if t in params.tasks]
    check_eval_inputs(params, run_dir, "data/language", "data/encoders", tasks)
    bench_params = with_eval_overrides(params, seeds=[0], episodes_per_task=episodes)
    jobs = eval_jobs(bench_params.eval, tasks)
    n = sum(len(j.episodes) for j in jobs)
    factory = TrainedPolicyFactory(bench_params, variant, str(run_dir), "data/encoders", "data/language")
    print(f"== eval throughput: {variant}-{train_seed}, {len(tasks)} tasks x {episodes} episodes = {n} episodes "
          f"per round (eval seed 0), workers 1 and 2 alternating, {repeats} rounds; each round starts its "
          f"workers, loads the policy and builds the simulators, as the stage does")

    times: dict[int, list[float]] = {1: [], 2: []}
    cpu: dict[int, list[float]] = {1: [], 2: []}
    last = {}
    for _ in range(repeats):
        for w in (1, 2):
            t, c = time.perf_counter(), _cpu_seconds()
            last[w] = run_jobs(jobs, factory, w)
            times[w].append(time.perf_counter() - t)
            cpu[w].append(_cpu_seconds() - c)
    for w in (1, 2):
        print(f"workers={w}: {n / median(times[w]):.3f} episodes/s ({fmt(times[w])} per {n} episodes); "
              f"CPU {median(cpu[w]) / n:.2f} s/episode (all processes)")
    print(f"speed-up 2 vs 1 workers: x{median(times[1]) / median(times[2]):.2f}; load average now "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (other processes slow the wall times)")
    print(f"episode time split (workers=1, last round): {_phase_split(last[1])}")

    # The default profile's budget: every training run x eval seed x task x episode, at the
    # measured 2-worker throughput (this sample's tasks stand in for the suite).
    ev = params.eval
    total = len(params.train_runs.runs) * len(ev.seeds) * len(params.tasks) * ev.episodes_per_task
    # CPU seconds do not grow with other processes' load as wall seconds do: an episode's own CPU
    # time (in its worker) and a stage's fixed start-up (interpreter, simulator, policy), spread
    # over 2 cores.
    ep_cpu = [c for jr in last[2] for c in jr.cpu_times]
    kps = sum(r.keyposes_used for jr in last[2] for r in jr.results)
    per_ep = statistics.fmean(ep_cpu)
    per_kp = sum(ep_cpu) / kps
    startup = max(0.0, median(cpu[2]) - sum(ep_cpu))
    stages = len(params.train_runs.runs)
    est = stages * startup / 2 + total * per_ep / 2
    worst = stages * startup / 2 + total * per_kp * ev.max_keyposes / 2
    print(f"budget ({params.profile}): {stages} eval stages x {len(ev.seeds)} eval seeds x {len(params.tasks)} tasks x "
          f"{ev.episodes_per_task} episodes = {total} episodes; CPU {per_ep:.2f} s/episode ({kps / len(ep_cpu):.1f} "
          f"keyposes, {per_kp:.2f} s/keypose), start-up {startup:.0f} CPU s/stage; on 2 idle cores "
          f"{est / 60:.0f} min at this policy's episode length, {worst / 60:.0f} min if every episode used "
          f"{ev.max_keyposes} keyposes (limit 120 min; measured wall here: {total * median(times[2]) / n / 60:.0f} min)")


def _cpu_seconds() -> float:
    """User + system CPU seconds of this process and its finished children (the pool's workers)."""
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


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
