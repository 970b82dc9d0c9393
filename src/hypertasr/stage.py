"""What every stage entry script shares: argument parsing, params, registry checks, bad input.

``load`` validates the params file against the schema (``hypertasr.config``), then the names
in it against the registries that own them (tasks: ``sim.registry``; variants:
``models.variants``), and the stage's own task, variant and seed, all before any work
starts.  ``run`` turns any :class:`~hypertasr.errors.InputError` into one line on stderr
and exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from hypertasr.config import Params, ParamsError, check, load_params
from hypertasr.errors import InputError
from hypertasr.models.variants import variant_names
from hypertasr.sim.registry import TASK_NAMES


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    return p


def load_run(description: str) -> tuple[argparse.Namespace, Params, str]:
    """What a stage of one trained run parses: ``--run <variant>-<seed>`` (checked against
    ``train_runs.runs``) and ``--params``; returns the arguments (with ``variant`` and ``seed``
    set from the run's name), the params and the run's name."""
    p = parser(description)
    p.add_argument("--run", required=True, metavar="VARIANT-SEED",
                   help="the run, '<variant>-<seed>' (one of train_runs.runs), e.g. gnfactor-0")
    args = p.parse_args()
    params = load(args, run=args.run)
    spec = params.train_runs.runs[args.run]
    args.variant, args.seed = spec.variant, spec.seed
    return args, params, args.run


def check_registries(params: Params) -> None:
    """Every task and variant that params name exists (ParamsError naming the key otherwise)."""
    for i, t in enumerate(params.tasks):
        check(t in TASK_NAMES, f"tasks[{i}]", f"unknown task '{t}'; known: {', '.join(TASK_NAMES)}")
    known = variant_names()
    named = [(f"train_runs.runs.{name}.variant", r.variant) for name, r in params.train_runs.runs.items()]
    named += [(f"report.saliency_variants[{i}]", v) for i, v in enumerate(params.report.saliency_variants)]
    named.append(("report.rollout_variant", params.report.rollout_variant))
    for key, v in named:
        check(v in known, key, f"unknown variant '{v}'; known: {', '.join(known)}")
    for name in params.variants:
        check(name in known, f"variants.{name}", f"unknown variant; known: {', '.join(known)}")


def load(args: argparse.Namespace, task: str | None = None, run: str | None = None) -> Params:
    """Params of ``args.params``, checked against the schema and the registries, and the stage's
    task and run (if given) against params; a ParamsError names the offending key."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    params = load_params(args.params, check_names=check_registries)
    if task is not None and task not in params.tasks:
        raise ParamsError(f"params key 'tasks': task '{task}' is not in tasks ({', '.join(params.tasks)})")
    if run is not None and run not in params.train_runs.runs:
        raise ParamsError(f"params key 'train_runs.runs': run '{run}' is not listed "
                          f"({', '.join(params.train_runs.runs)})")
    return params


STAGE_TIMING_ROOT = Path("runs/timing/stages")
"""Where every stage but the report writes its wall and CPU seconds (``<stage name>.json``)."""


@contextlib.contextmanager
def timed(name: str, root: str | Path = STAGE_TIMING_ROOT) -> Iterator[None]:
    """Time the stage's work; when it succeeds, write ``<root>/<name>.json``: wall seconds and CPU
    seconds (this process and its finished children, such as the eval workers).  Machine-dependent
    by nature, so the golden hash check skips ``runs/timing/``; the report's stage-time table reads
    them."""
    t0, c0 = time.perf_counter(), os.times()
    yield
    t1, c1 = time.perf_counter(), os.times()
    # Here, not at the top: hypertasr.io loads torch, and bad input must exit before torch loads.
    from hypertasr.io.jsonfile import write_json

    cpu = sum(getattr(c1, k) - getattr(c0, k) for k in ("user", "system", "children_user", "children_system"))
    Path(root).mkdir(parents=True, exist_ok=True)  # DVC removes a stage's outputs before it runs
    write_json(Path(root) / f"{name}.json", {"stage": name, "wall_s": round(t1 - t0, 3), "cpu_s": round(cpu, 3)})


def run(main: Callable[[], None]) -> None:
    """Run a stage's ``main``; bad input (any ``InputError``: params, a task, a corrupt demo file,
    a missing upstream output) becomes one line on stderr and exit status 2 instead of a traceback."""
    try:
        main()
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
