"""Stage output hashes from dvc.lock, and the platform class they hold on.

CI reruns the whole DAG on the toy profile and compares every stage's output
hashes with the golden ones in tests/golden/.  DVC's hashes are content hashes
(md5 of each file; a folder's hash is over its files' hashes), and every
output is written deterministically (sorted JSON, raw .npy tensors, h5 with no
timestamps), so equal hashes mean equal bytes.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path

import yaml

# Outputs that hold wall-clock measurements: not compared (their bytes change run to run).
TIMING_PREFIXES = (
    "runs/timing/",
    # the report's compute-cost table (paper Table 8) shows seconds per 1k steps from runs/timing/;
    # the report page itself leaves them out so that its bytes stay comparable
    "reports/tables/compute",
)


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


def cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def platform_class() -> dict[str, str | int]:
    """What must match for golden hashes to be comparable.

    Stage commands pin torch to AVX2 kernels (ATEN_CPU_CAPABILITY, ONEDNN_MAX_CPU_ISA),
    llvmpipe to 256-bit vectors and every thread count to 1, so AVX-512 and AVX2
    x86-64 machines are expected to agree; a machine without AVX2 is another class.
    """
    flags = cpu_flags()
    isa = "avx2" if "avx2" in flags else "pre-avx2"
    return {"machine": platform.machine(), "isa": isa, "threads": 1,
            "llvmpipe_vector_width": int(os.environ.get("LP_NATIVE_VECTOR_WIDTH", "256"))}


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
