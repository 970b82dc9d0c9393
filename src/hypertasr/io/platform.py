"""The platform a result depends on: the CPU class, the package lock and the pinned environment.

``platform_class`` is what golden hashes are keyed by (docs/determinism.md).  A remote
evaluation worker compares its :func:`fingerprint` (that class, the package lock's hash, the
package source's hash, the Python version and the values of the environment pins,
``PINNED_ENV``) with the driver's and refuses to run on any difference
(:func:`check_fingerprint`): an episode on another platform could give other bytes.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shlex
from pathlib import Path

import yaml

LOCK_FILE = "requirements.lock"
PACKAGE_DIR = Path(__file__).resolve().parents[1]
PROJECT_ROOT = PACKAGE_DIR.parents[1]
"""The checkout this package runs from (an editable install), where its lock lies."""

PINNED_ENV = (
    "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OPENBLAS_CORETYPE", "ATEN_CPU_CAPABILITY",
    "ONEDNN_MAX_CPU_ISA", "MKL_CBWR", "NPY_DISABLE_CPU_FEATURES", "LP_NUM_THREADS", "LP_NATIVE_VECTOR_WIDTH",
    "PYTHONHASHSEED",
)
"""The environment variables every stage command pins (``vars: pins`` in dvc.yaml; a test keeps
the two lists equal)."""
UNSET = "(unset)"


class PlatformMismatch(RuntimeError):
    """A worker's platform differs from the driver's; the message names each differing item."""


def cpu_info() -> dict[str, str]:
    """The first processor's /proc/cpuinfo fields (empty where there is none)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return {}
    info: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            break
        key, _, value = line.partition(":")
        info[key.strip()] = value.strip()
    return info


def cpu_flags() -> set[str]:
    return set(cpu_info().get("flags", "").split())


def platform_class() -> dict[str, str | int]:
    """What must match for golden hashes to be comparable.

    The stage commands pin torch to AVX2 kernels (ATEN_CPU_CAPABILITY, ONEDNN_MAX_CPU_ISA), MKL to
    one code path (MKL_CBWR), OpenBLAS to its Haswell kernels, numpy to its AVX2 loops, llvmpipe to
    256-bit vectors and every thread count to 1. What no setting reaches are the approximate
    reciprocal instructions (``rcpps``/``rsqrtps``) in PhysX's box-box contacts and in MKL's vector
    maths behind torch's float unary ops: their bits differ between CPU vendors. So the class
    carries the vendor, and x86-64 machines with AVX2 of one vendor are expected to agree whatever
    their model. docs/determinism.md has the evidence for each pin.
    """
    isa = "avx2" if "avx2" in cpu_flags() else "pre-avx2"
    return {"machine": platform.machine(), "isa": isa, "threads": 1,
            "llvmpipe_vector_width": int(os.environ.get("LP_NATIVE_VECTOR_WIDTH", "256")),
            "cpu_vendor": cpu_info().get("vendor_id", "unknown")}


def lock_hash(root: str | Path) -> str:
    """sha256 of the package lock (requirements.lock), or 'none' if there is none."""
    p = Path(root) / LOCK_FILE
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "none"


def code_hash(package_dir: str | Path = PACKAGE_DIR) -> str:
    """sha256 over the package's source files (each relative path and its bytes, in path order)."""
    h = hashlib.sha256()
    root = Path(package_dir)
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def read_stage_pins(dvc_yaml: str | Path) -> dict[str, str]:
    """NAME -> value of the pins every stage command of ``dvc_yaml`` starts with (``vars: pins``)."""
    (pins,) = [v["pins"] for v in yaml.safe_load(Path(dvc_yaml).read_text())["vars"]
               if isinstance(v, dict) and "pins" in v]
    words = shlex.split(pins)
    if words[:1] != ["env"]:
        raise ValueError(f"{dvc_yaml}: the pins do not start with 'env': {pins!r}")
    return dict(w.split("=", 1) for w in words[1:])


def pinned_env() -> dict[str, str]:
    """This process's values of the pins that are set (what a remote worker's environment gets)."""
    return {k: os.environ[k] for k in PINNED_ENV if k in os.environ}


def fingerprint() -> dict[str, str]:
    """Everything a worker must share with the driver: the platform class, the lock's hash, the
    package's source, the Python version and each pin's value (``UNSET`` where it is not set)."""
    return {**{k: str(v) for k, v in platform_class().items()}, "lock_sha256": lock_hash(PROJECT_ROOT),
            "code_sha256": code_hash(), "python": platform.python_version(),
            **{f"env {k}": os.environ.get(k, UNSET) for k in PINNED_ENV}}


def fingerprint_differences(driver: dict[str, str], worker: dict[str, str]) -> list[str]:
    """One line per item that differs: ``"<item>: driver <value>, worker <value>"``."""
    return [f"{k}: driver {driver.get(k)!r}, worker {worker.get(k)!r}"
            for k in sorted(set(driver) | set(worker)) if driver.get(k) != worker.get(k)]


def check_fingerprint(driver: dict[str, str], where: str) -> None:
    """Raise :class:`PlatformMismatch` unless this process's fingerprint is ``driver``'s."""
    diffs = fingerprint_differences(driver, fingerprint())
    if diffs:
        raise PlatformMismatch(f"{where} refuses to run: its platform differs from the driver's: "
                               + "; ".join(diffs))
