"""What every stage entry script shares: argument parsing, params, logging."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable

from hypertasr.config import Params, ParamsError, load_params
from hypertasr.errors import InputError


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    return p


def load(args: argparse.Namespace, task: str | None = None, variant: str | None = None,
         seed: int | None = None) -> Params:
    """Validate params (and the task, variant and seed, if given) before any work starts;
    exit 2 on bad input."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        params = load_params(args.params)
        if task is not None and task not in params.tasks:
            raise ParamsError(f"params key 'tasks': task '{task}' is not in tasks ({', '.join(params.tasks)})")
        if variant is not None and variant not in params.train_runs.variants:
            raise ParamsError(f"params key 'train_runs.variants': variant '{variant}' is not listed "
                              f"({', '.join(params.train_runs.variants)})")
        if seed is not None and seed not in params.train_runs.seeds:
            raise ParamsError(f"params key 'train_runs.seeds': seed {seed} is not listed "
                              f"({', '.join(map(str, params.train_runs.seeds))})")
    except ParamsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from exc
    return params


def run(main: Callable[[], None]) -> None:
    """Run a stage's ``main``; bad input (any ``InputError``: params, a task, a corrupt demo file)
    becomes one line on stderr and exit status 2 instead of a traceback."""
    try:
        main()
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
