#!/usr/bin/env python
"""Fan DVC stages out as one job each, through submitit (SLURM, or local processes).

Each job works in a clone of its own at one commit:

    git clone REPO DIR && git checkout REV
    (the remote: the launcher's resolved default remote, written to the clone's .dvc/config.local)
    dvc repro --pull STAGE        # upstream restored from the run-cache; STAGE run unless cached
    python -m hypertasr push STAGE  # its outputs, the run-cache and every entry's outputs

and reports which stages it ran and which it restored.  Afterwards ``dvc repro --pull`` in any
clone collects the results without running them.  Run the upstream stages first (one job for
``language``, ``progress_encoder``, ``backbone`` and their data, then ``train@*``, then
``eval@*``): a job whose upstream is not in the run-cache runs it itself, which is correct
but repeats the work in every job.  docs/cluster.md has the recipe.

Examples:

    python scripts/fanout.py --dry-run 'train@*'
    python scripts/fanout.py --cluster slurm --partition gpu --gpus-per-node 1 'train@*'
    python scripts/fanout.py --cluster local dataset 'val_demos@pick_*'
"""

from __future__ import annotations

import argparse
import fnmatch
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class StageJob:
    """One stage to reproduce in a clone of its own; called in the job's process."""

    stage: str
    clone_url: str
    rev: str
    workdir: str
    remote_name: str
    remote_url: str | None = None
    """Written to the clone's .dvc/config.local as the remote's url (an absolute path or a
    url); None keeps what the clone's config (and ``config_local``) says."""
    config_local: str | None = None
    """The launcher's .dvc/config.local, copied into the clone (e.g. an S3 endpointurl)."""
    bin_dir: str = field(default_factory=lambda: str(Path(sys.executable).parent))
    """Where ``dvc`` and the stages' ``python`` are: the launcher's environment."""

    def clone_dir(self) -> Path:
        return Path(self.workdir) / re.sub(r"[^A-Za-z0-9_.-]", "_", self.stage)

    def __call__(self) -> dict:
        clone = self.clone_dir()
        if clone.exists():  # a rerun of this job: start from a fresh clone
            shutil.rmtree(clone)
        clone.parent.mkdir(parents=True, exist_ok=True)
        env = dict(os.environ)
        env["PATH"] = self.bin_dir + os.pathsep + env.get("PATH", "")
        env["PYTHONPATH"] = str(clone / "src")  # the clone's code, not an editable install's
        env["DVC_NO_ANALYTICS"] = "1"
        _check(["git", "clone", "--quiet", "--no-checkout", self.clone_url, str(clone)], None, env)
        _check(["git", "checkout", "--quiet", self.rev], clone, env)
        if self.config_local is not None:
            (clone / ".dvc" / "config.local").write_text(self.config_local)
        if self.remote_url is not None:
            _check(["dvc", "remote", "add", "--local", "--default", "--force", self.remote_name,
                    self.remote_url], clone, env)
        log = _check(["dvc", "repro", "--pull", self.stage], clone, env)
        # Not plain `dvc push --run-cache STAGE`: an upstream stage this job ran itself would
        # reach the remote as a run-cache entry without its outputs (hypertasr.runcache).
        _check(["python", "-m", "hypertasr", "push", self.stage], clone, env)
        restored, ran, pulled = parse_repro_log(log)
        return {"stage": self.stage, "clone": str(clone), "ran": ran, "restored": restored,
                "pulled": pulled}


def _check(cmd: Sequence[str], cwd: Path | None, env: dict[str, str]) -> str:
    """Run ``cmd``; print and return its output; raise on a non-zero exit (the job fails)."""
    print("$", " ".join(cmd), flush=True)
    r = subprocess.run(list(cmd), cwd=cwd, env=env, capture_output=True, text=True)
    out = r.stdout + r.stderr
    print(out, flush=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {r.returncode}:\n{out[-4000:]}")
    return out


def parse_repro_log(log: str) -> tuple[list[str], list[str], list[str]]:
    """(restored from the run-cache, ran, pulled) stage names, in the order a ``dvc repro --pull``
    log names them; "pulled" are stages the committed dvc.lock already had, whose outputs came
    from the remote."""
    restored = re.findall(r"Stage '([^']+)' is cached - skipping run", log)
    ran = re.findall(r"Running stage '([^']+)'", log)
    pulled = re.findall(r"Pulling data for stage: '([^']+)'", log)
    return restored, ran, pulled


def list_stages(repo: Path) -> list[str]:
    """Every stage name of ``repo``'s dvc.yaml, foreach items expanded (``train@gnfactor-0``)."""
    out = subprocess.run(["dvc", "stage", "list", "--name-only"], cwd=repo, check=True,
                         capture_output=True, text=True, env=_dvc_env()).stdout
    return [line.strip() for line in out.splitlines() if line.strip()]


def select(stages: Sequence[str], patterns: Sequence[str]) -> list[str]:
    """The stages matching any of the glob ``patterns``, in dvc.yaml order; a pattern that
    matches nothing is an error naming the stages there are."""
    chosen = [s for s in stages if any(fnmatch.fnmatchcase(s, p) for p in patterns)]
    for p in patterns:
        if not any(fnmatch.fnmatchcase(s, p) for s in stages):
            raise SystemExit(f"pattern {p!r} matches no stage; stages: {', '.join(stages)}")
    return chosen


def default_remote(repo: Path) -> tuple[str, str]:
    """(name, url) of ``repo``'s default DVC remote, its .dvc/config.local included; a local
    path comes back absolute (a relative one is resolved from .dvc/, as DVC does)."""
    from dvc.config import Config

    config = Config(dvc_dir=str(repo / ".dvc"))
    name = config["core"].get("remote")
    if not name:
        raise SystemExit(f"{repo} has no default DVC remote (dvc remote default NAME)")
    return name, str(config["remote"][name]["url"])


def _dvc_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["DVC_NO_ANALYTICS"] = "1"
    return env


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True,
                          text=True).stdout.strip()


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="docs/cluster.md has the whole recipe (SLURM, Ray, torchrun).",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("patterns", nargs="+", metavar="PATTERN",
                   help="stage names or globs ('train@*', 'eval@3dda*'); quote them")
    p.add_argument("--repo", type=Path, default=None,
                   help="the repository whose stages are listed and cloned (default: the one "
                        "holding the current directory)")
    p.add_argument("--clone-url", default=None,
                   help="what the jobs git-clone (default: --repo's path, which the nodes must "
                        "see)")
    p.add_argument("--rev", default="HEAD", help="the commit every job checks out (default HEAD)")
    p.add_argument("--remote-url", default=None,
                   help="the remote the jobs pull from and push to (default: --repo's default "
                        "remote, .dvc/config.local included, made absolute)")
    p.add_argument("--workdir", type=Path, default=None,
                   help="where the clones and submitit's logs go (default: ../hypertasr-fanout "
                        "beside --repo); the nodes must see it")
    p.add_argument("--cluster", choices=["slurm", "local", "debug"], default=None,
                   help="submitit executor: slurm, local (one process per job on this machine) "
                        "or debug (in this process, one after another; a failure opens pdb); default: slurm where "
                        "sbatch exists, else local")
    p.add_argument("--partition", default=None, help="SLURM partition")
    p.add_argument("--timeout-min", type=int, default=240, help="per-job time limit (minutes)")
    p.add_argument("--cpus-per-task", type=int, default=4,
                   help="CPU cores per job (the stages pin their own thread counts)")
    p.add_argument("--gpus-per-node", type=int, default=0,
                   help="GPUs per job (train.world_size > 1 needs that many)")
    p.add_argument("--mem-gb", type=int, default=16, help="memory per job (GB)")
    p.add_argument("--array-parallelism", type=int, default=64,
                   help="at most this many array tasks run at once (SLURM)")
    p.add_argument("--dry-run", action="store_true",
                   help="print the stages and the job set-up, submit nothing")
    p.add_argument("--no-wait", action="store_true",
                   help="submit and print the job ids; do not wait for the results")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    repo = (args.repo or Path(_git(Path.cwd(), "rev-parse", "--show-toplevel"))).resolve()
    rev = _git(repo, "rev-parse", args.rev)
    if _git(repo, "status", "--porcelain", "--untracked-files=no"):
        print(f"warning: {repo} has uncommitted changes; the jobs run commit {rev[:12]} "
              "without them", file=sys.stderr)
    stages = select(list_stages(repo), args.patterns)
    remote_name, remote_url = default_remote(repo)
    if args.remote_url:
        remote_url = args.remote_url
    local = repo / ".dvc" / "config.local"
    workdir = (args.workdir or repo.parent / "hypertasr-fanout").resolve()
    jobs = [StageJob(stage=s, clone_url=args.clone_url or str(repo), rev=rev,
                     workdir=str(workdir / rev[:12]), remote_name=remote_name,
                     remote_url=remote_url,
                     config_local=local.read_text() if local.is_file() else None)
            for s in stages]
    print(f"{len(jobs)} stage(s) at {rev[:12]}, remote {remote_name} = {remote_url}:")
    for j in jobs:
        print(f"  {j.stage}  ->  {j.clone_dir()}")
    if args.dry_run:
        return 0

    import submitit

    cluster = args.cluster or ("slurm" if shutil.which("sbatch") else "local")
    executor = submitit.AutoExecutor(folder=workdir / "submitit" / "%j", cluster=cluster)
    executor.update_parameters(
        name="hypertasr-fanout", timeout_min=args.timeout_min, cpus_per_task=args.cpus_per_task,
        mem_gb=args.mem_gb, gpus_per_node=args.gpus_per_node,
        slurm_array_parallelism=args.array_parallelism,
        **({"slurm_partition": args.partition} if args.partition else {}))
    with executor.batch():  # one SLURM job array
        submitted = [executor.submit(j) for j in jobs]
    for j, s in zip(jobs, submitted, strict=True):
        print(f"  {j.stage}: job {s.job_id}")
    if args.no_wait:
        return 0
    failed = 0
    for j, s in zip(jobs, submitted, strict=True):
        try:
            r = s.result()
        except submitit.core.utils.FailedJobError as e:  # report it, then exit non-zero
            failed += 1
            print(f"FAILED {j.stage} (job {s.job_id}): {e}", file=sys.stderr)
            continue
        print(f"{r['stage']}: ran {r['ran'] or 'nothing'}; restored from the run-cache "
              f"{r['restored'] or 'nothing'}; pulled {len(r['pulled'])} stage(s) of dvc.lock")
    print(f"{len(jobs) - failed} of {len(jobs)} job(s) done; collect them with "
          "`dvc repro --pull` in any clone")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
