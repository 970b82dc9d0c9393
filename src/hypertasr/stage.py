"""What every stage entry script shares: argument parsing, params, logging."""

from __future__ import annotations

import argparse
import logging
import sys

from hypertasr.config import Params, ParamsError, load_params


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    return p


def load(args: argparse.Namespace, task: str | None = None) -> Params:
    """Validate params (and the task, if given) before any work starts; exit 2 on bad input."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        params = load_params(args.params)
        if task is not None and task not in params.tasks:
            raise ParamsError(f"params key 'tasks': task '{task}' is not in tasks ({', '.join(params.tasks)})")
    except ParamsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from exc
    return params
