"""Everything an evaluation reads, checked before its first episode.

A missing checkpoint or frozen encoder, a task that is not in params, eval
settings out of range or an instruction missing from the language table is an
:class:`~hypertasr.errors.InputError` that names it, so a stage exits 2 before
any simulator starts and before any output is touched.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.config.schema import ParamsError, from_dict, to_dict
from hypertasr.encoders.language import EmbeddingTable
from hypertasr.errors import InputError
from hypertasr.sim.registry import suite_instructions


def with_eval_overrides(params: Params, **overrides) -> Params:
    """``params`` with some ``eval`` keys replaced, validated like the params file (an InputError
    names the key)."""
    if not overrides:
        return params
    data = {**to_dict(params.eval), **{k: v for k, v in overrides.items() if v is not None}}
    try:
        ev = from_dict(type(params.eval), {k: list(v) if isinstance(v, tuple) else v for k, v in data.items()},
                       "eval")
        new = dataclasses.replace(params, eval=ev)
        new.validate("")
    except ParamsError as exc:
        raise InputError(str(exc)) from None
    return new


def check_tasks(params: Params, tasks: Sequence[str] | None) -> list[str]:
    """``tasks`` (default: params ``tasks``), each of which must be in params ``tasks``."""
    tasks = list(params.tasks if tasks is None else tasks)
    for t in tasks:
        if t not in params.tasks:
            raise InputError(f"unknown task '{t}': not in params tasks ({', '.join(params.tasks)})")
    if not tasks:
        raise InputError("no tasks to evaluate")
    return tasks


def check_run(run_dir: str | Path) -> Path:
    """The ``train@`` output folder ``run_dir``, which must hold the weights and their fingerprint."""
    run_dir = Path(run_dir)
    for name in ("model.safetensors", "fingerprint.txt"):
        if not (run_dir / name).is_file():
            raise InputError(f"checkpoint {run_dir / name} is missing (run the train stage of {run_dir.name})")
    return run_dir


def check_eval_inputs(params: Params, run_dir: str | Path, language_dir: str | Path, encoders_root: str | Path,
                      tasks: Sequence[str] | None = None) -> list[str]:
    """Everything an eval run reads, checked before the first episode; returns the tasks."""
    tasks = check_tasks(params, tasks)
    check_run(run_dir)
    for name in ("backbone", "progress_encoder"):
        if not (Path(encoders_root) / name / "model").is_dir():
            raise InputError(f"frozen encoder {Path(encoders_root) / name / 'model'} is missing")
    if not (Path(language_dir) / "index.json").is_file():
        raise InputError(f"language table {Path(language_dir) / 'index.json'} is missing")
    table = EmbeddingTable(language_dir)
    missing = [s for s in suite_instructions(tasks) if s not in table.rows]
    if missing:
        raise InputError(f"instruction {missing[0]!r} (and {len(missing) - 1} more) is not in the language "
                         f"table {language_dir}; rerun the language stage")
    return tasks
