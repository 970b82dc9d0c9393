"""Stage output hashes from dvc.lock, the platform class they hold on, and the host they came from.

CI reruns the whole DAG on the toy profile and compares every stage's output
hashes with the golden ones in tests/golden/.  DVC's hashes are content hashes
(md5 of each file; a folder's hash is over its files' hashes), and every
output is written deterministically (sorted JSON, raw .npy tensors, h5 with no
timestamps), so equal hashes mean equal bytes.

The golden file holds one entry per platform class it was made on.  Each entry
also records the host (CPU vendor and model, the package lock's hash), so that
a hash change on another host names what differs about it; and the per-file
hashes of the data stages, so that a failure names the first differing file.
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

import yaml

from hypertasr.io.jsonfile import read_json, write_json

# The platform class lives in io.platform (evaluation workers check it too); re-exported here.
from hypertasr.io.platform import cpu_info, lock_hash
from hypertasr.io.platform import platform_class as platform_class

# Outputs that hold wall-clock measurements: not compared (their bytes change run to run).
TIMING_PREFIXES = (
    "runs/timing/",
    # the report's compute-cost table (paper Table 8) shows seconds per 1k steps from runs/timing/;
    # the report page itself leaves them out so that its bytes stay comparable
    "reports/tables/compute",
)
FILE_LEVEL_STAGES = ("demos@", "keyposes@", "val_demos@", "val_keyposes@")
"""Stages whose folders are also recorded file by file, to name the first differing file."""


def stage_hashes(lock_path: str | Path) -> dict[str, dict[str, str]]:
    """{stage: {output path: md5}} from a dvc.lock."""
    lock = yaml.safe_load(Path(lock_path).read_text())
    out: dict[str, dict[str, str]] = {}
    for stage, info in sorted(lock.get("stages", {}).items()):
        outs = {}
        for o in info.get("outs", []):
            if o["path"].startswith(TIMING_PREFIXES):
                continue
            outs[o["path"]] = o["md5"]
        out[stage] = outs
    return out


def file_hashes(repo: str | Path, stages: dict[str, dict[str, str]]) -> dict[str, dict[str, str]]:
    """{stage: {output path/relpath: md5}} for the folder outputs of the data stages, read from
    the repo's DVC cache (the ``.dir`` listing of each folder hash)."""
    cache = Path(repo) / ".dvc" / "cache" / "files" / "md5"
    out: dict[str, dict[str, str]] = {}
    for stage, outs in stages.items():
        if not stage.startswith(FILE_LEVEL_STAGES):
            continue
        files = {}
        for path, md5 in outs.items():
            listing = cache / md5[:2] / md5[2:]
            if md5.endswith(".dir") and listing.is_file():
                for entry in read_json(listing):
                    files[f"{path}/{entry['relpath']}"] = entry["md5"]
        out[stage] = dict(sorted(files.items()))
    return out


def host_record(root: str | Path) -> dict[str, str]:
    """Not part of the class, but named when hashes differ: the CPU and the package lock."""
    info = cpu_info()
    return {
        "cpu_vendor": info.get("vendor_id", "unknown"),
        "cpu_model": info.get("model name", platform.processor() or "unknown"),
        "cpu_family_model": f"{info.get('cpu family', '?')}/{info.get('model', '?')}",
        "lock_sha256": lock_hash(root),
        "python": platform.python_version(),
    }


def load_golden(path: str | Path) -> list[dict]:
    """The entries of a golden file (one per platform class)."""
    return read_json(path)["entries"]


def entry_for(entries: list[dict], cls: dict) -> dict | None:
    return next((e for e in entries if e["platform"] == cls), None)


def write_golden(path: str | Path, entry: dict) -> None:
    """Add ``entry`` to the golden file, replacing the one of the same platform class."""
    path = Path(path)
    entries = [e for e in (load_golden(path) if path.is_file() else []) if e["platform"] != entry["platform"]]
    entries.append(entry)
    entries.sort(key=lambda e: json.dumps(e["platform"], sort_keys=True))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, {"entries": entries})


def diff_hashes(expected: dict, actual: dict) -> list[str]:
    """Human-readable differences between two {stage: {path: md5}} maps."""
    lines = []
    for stage in sorted(set(expected) | set(actual)):
        e, a = expected.get(stage), actual.get(stage)
        if e is None:
            lines.append(f"{stage}: new stage (not in golden)")
        elif a is None:
            lines.append(f"{stage}: missing (in golden, not produced)")
        elif e != a:
            for path in sorted(set(e) | set(a)):
                if e.get(path) != a.get(path):
                    lines.append(f"{stage}: {path}: golden {e.get(path)} != now {a.get(path)}")
    return lines


def dag_order(dvc_yaml: str | Path, stages: list[str], tasks: list[str] | None = None) -> list[str]:
    """``stages`` sorted as the DAG runs them: by the order of their definitions in dvc.yaml,
    then (for foreach stages) by task order."""
    names = list(yaml.safe_load(Path(dvc_yaml).read_text())["stages"])
    tasks = tasks or []

    def key(stage: str):
        base, _, item = stage.partition("@")
        rank = names.index(base) if base in names else len(names)
        sub = tasks.index(item) if item in tasks else len(tasks)
        return (rank, sub, item)

    return sorted(stages, key=key)


def first_difference(golden: dict, stages: dict, files: dict, order: list[str]) -> str:
    """One paragraph: the first stage in DAG order whose hashes differ, its differing files (for
    data stages), and how many stages differ in all."""
    differing = [s for s in order if golden["stages"].get(s) != stages.get(s)]
    differing += sorted(s for s in set(golden["stages"]) ^ set(stages) if s not in differing)
    if not differing:
        return ""
    first = differing[0]
    lines = [f"first differing stage in DAG order: {first} ({len(differing)} of "
             f"{len(set(golden['stages']) | set(stages))} stages differ)"]
    g_files, n_files = golden.get("files", {}).get(first), files.get(first)
    if g_files is not None and n_files is not None:
        bad = [p for p in sorted(set(g_files) | set(n_files)) if g_files.get(p) != n_files.get(p)]
        lines.append(f"  differing files of {first}: {', '.join(bad) or '(none: the folder listing differs)'}")
    return "\n".join(lines)


def host_differences(golden_host: dict, here: dict) -> list[str]:
    """Which recorded host items differ: the named suspects for a hash change."""
    return [f"{k}: golden {golden_host.get(k)!r}, here {here.get(k)!r}"
            for k in sorted(set(golden_host) | set(here)) if golden_host.get(k) != here.get(k)]
