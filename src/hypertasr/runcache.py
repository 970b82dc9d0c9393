"""Push a run-cache that another clone can restore from: every entry, with the outputs it names.

``dvc push --run-cache`` sends every entry under ``.dvc/cache/runs``, but only the outputs that
the workspace's dvc.lock names (with targets, only theirs). A stage that ran twice under one
run-cache key therefore leaves an entry whose outputs never reach the remote. This happens after
``dvc repro --force``, and in a fan-out job that ran an upstream stage itself. Every stage here
writes a timing file, so two runs of one stage always give two entries.

In another clone, ``dvc repro --pull`` restores a stage from the newest entry of its key, by the
entry file's mtime (``dvc.stage.cache.StageCache._load``). After a fetch, that order is whatever
order the files were downloaded in. When the newest entry is the incomplete one, the stage runs
again instead of being restored.

:func:`push` closes that gap in three steps:

- it drops local entries whose cached outputs are gone from the local cache (after a ``dvc gc``),
  because no clone can restore from them;
- it runs ``dvc push --run-cache`` (with ``--with-deps`` when targets are given);
- it pushes the outputs of every remaining entry.

DVC keeps no run-cache entry for a stage with a ``cache: false`` output that is not a metric or a
plot (``dataset``, ``oracle``, ``saliency@``, ``summary@``, ``report``): those outputs are committed
to git instead, and such a stage runs again in a clone that lacks its other outputs (docs/cluster.md).
Every stage's timing record is a ``cache: false`` metric, which DVC does keep in the entry.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger(__name__)


@dataclass
class PushReport:
    """What :func:`push` did."""

    entries: int = 0
    """Run-cache entries in the local cache after the drop (all were sent)."""
    dropped: list[str] = field(default_factory=list)
    """Commands of the entries dropped because their outputs are gone from the local cache."""
    objects: int = 0
    """Objects named by the entries' outputs that the remote got in the last step (0 when it
    had them all)."""
    failed: int = 0
    """Objects that failed to transfer in the last step."""


def entries(runs_dir: str | Path) -> Iterator[tuple[str, str]]:
    """(key, value) of every entry under a run-cache folder ``.dvc/cache/runs/<kk>/<key>/<value>``,
    in path order."""
    root = Path(runs_dir)
    if not root.is_dir():
        return
    for prefix in sorted(root.iterdir()):
        for key in sorted(prefix.iterdir()) if prefix.is_dir() else ():
            for value in sorted(key.iterdir()) if key.is_dir() else ():
                yield key.name, value.name


def push(root: str | Path = ".", targets: Sequence[str] = (), remote: str | None = None,
         jobs: int | None = None) -> PushReport:
    """Push the run-cache of the DVC project at ``root`` so that every entry it sends is
    restorable: ``dvc push --run-cache [--with-deps TARGETS]``, then the outputs of every entry.

    ``remote`` is a remote's name (default: the project's default remote). Raises
    ``dvc.exceptions.UploadError`` when any object fails to upload."""
    from dvc.exceptions import UploadError
    from dvc.repo import Repo

    report = PushReport()
    # DVC builds an entry's stage at the relative path dvc.yaml, resolved from the working folder.
    with contextlib.chdir(os.fspath(root)), Repo(".") as repo:
        repo.cloud.get_remote(remote)  # a missing or unknown remote fails here, before any change
        for target in targets:
            repo.stage.collect(target)  # and so does an unknown stage
        cache = repo.stage_cache
        keep: list[tuple[str, str]] = []
        for key, value in list(entries(cache.cache_dir)):
            entry = cache._load_cache(key, value)
            if entry is None:
                continue
            stage = cache._create_stage(entry, wdir=repo.root_dir)
            if not all(out.use_cache for out in stage.outs):
                continue  # cache: false outputs travel in git, not here
            if any(out.changed_cache() for out in stage.outs):
                Path(cache._get_cache_path(key, value)).unlink()
                report.dropped.append(entry["cmd"])
                log.warning("dropped a run-cache entry whose outputs are gone from the local "
                            "cache: %s", entry["cmd"])
                continue
            keep.append((key, value))
        report.entries = len(keep)
        repo.push(targets=list(targets) or None, remote=remote, jobs=jobs, run_cache=True,
                  with_deps=bool(targets))
        objs = set()
        for used in cache.get_used_objs(keep).values():
            objs |= used
        result = repo.cloud.push(objs, jobs=jobs, remote=remote)
        report.objects, report.failed = len(result.transferred), len(result.failed)
    if report.failed:
        raise UploadError(report.failed)
    return report
