"""No approximate floating-point instruction runs in the simulation the stages use.

``rcpps``/``rsqrtps`` give results whose low bits differ between CPU vendors (Intel and AMD
tables differ), so any PhysX code path that runs them makes demos host-dependent. This test runs
demo generation with a copy of SAPIEN's library in which every such instruction is replaced by an
undefined-opcode instruction of the same length (``ud1``/``ud0``): executing one kills the process
with SIGILL. With the suite's scene config (PCM off, ``hypertasr.sim.make.SCENE_CONFIG``) every
task must run clean; with ManiSkill's default (PCM on) the box-box contact code must trip it, which
shows the trap works. docs/determinism.md explains why.
"""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.sim

ROOT = Path(__file__).resolve().parents[2]
APPROX = {0x53: 0xB9, 0x52: 0xFF}
"""Second opcode byte: rcpps (0F 53 /r) -> ud1 (0F B9 /r), rsqrtps (0F 52 /r) -> ud0 (0F FF /r)."""



def _sapien_pkg() -> Path:
    """SAPIEN's package folder, found without importing it (importing it loads libsapien)."""
    import importlib.util

    return Path(importlib.util.find_spec("sapien").origin).parent


def _sapien_libs() -> Path:
    return _sapien_pkg().parent / "sapien.libs"


def patch_approx(src: Path, dst: Path) -> int:
    """Copy ``src`` to ``dst`` with every rcpps/rsqrtps of .text replaced; returns how many."""
    hdr = subprocess.run(["objdump", "-h", str(src)], capture_output=True, text=True, check=True).stdout
    size, vma, off = (int(x, 16) for x in
                      re.search(r"\.text\s+([0-9a-f]+)\s+([0-9a-f]+)\s+[0-9a-f]+\s+([0-9a-f]+)", hdr).groups())
    dis = subprocess.run(["objdump", "-d", "--section=.text", str(src)], capture_output=True, text=True,
                         check=True).stdout
    data = bytearray(src.read_bytes())
    n = 0
    for m in re.finditer(r"^\s*([0-9a-f]+):\s+((?:[0-9a-f]{2} )+)\s*v?(?:rcpps|rsqrtps)\s", dis, re.M):
        addr, raw = int(m.group(1), 16), bytes.fromhex(m.group(2).replace(" ", ""))
        i = raw.index(0x0F)
        assert raw[i + 1] in APPROX and raw[i + 2] >= 0xC0, f"unexpected encoding {raw.hex()} at {addr:#x}"
        fo = addr - vma + off
        assert vma <= addr < vma + size and bytes(data[fo:fo + len(raw)]) == raw
        data[fo + i + 1] = APPROX[raw[i + 1]]
        n += 1
    dst.write_bytes(data)
    return n


@pytest.fixture(scope="module")
def trapped_lib(tmp_path_factory) -> Path:
    if shutil.which("objdump") is None:
        pytest.skip("SKIPPED: objdump (binutils) is not installed, so the trapped library cannot be built")
    libs = _sapien_libs()
    d = tmp_path_factory.mktemp("trapped") / "sapien.libs"
    d.mkdir()
    for f in libs.iterdir():  # the rest of SAPIEN's libraries, found through libsapien's $ORIGIN rpath
        if f.name != "libsapien.so":
            (d / f.name).symlink_to(f)
    n = patch_approx(libs / "libsapien.so", d / "libsapien.so")
    assert n > 0, "no rcpps/rsqrtps found in libsapien.so: the premise of this test changed"
    return d / "libsapien.so"


def _run_demos(lib: Path, tasks: list[str], out: Path, pcm: bool) -> subprocess.CompletedProcess:
    code = f"""
import ctypes, glob, os
oidn = sorted(glob.glob({str(_sapien_pkg() / "oidn_library")!r} + "/libOpenImageDenoise*.so.*"))
for f in [f for f in oidn if "_core" in f] + [f for f in oidn if "_core" not in f and "cuda" not in f]:
    ctypes.CDLL(f, mode=ctypes.RTLD_GLOBAL)  # what libsvulkan2 needs, before sapien loads it
ctypes.CDLL({str(_sapien_libs() / "libsvulkan2.so")!r}, mode=ctypes.RTLD_GLOBAL)
ctypes.CDLL({str(lib)!r}, mode=ctypes.RTLD_GLOBAL)  # same soname: pysapien binds to this copy
import hypertasr.sim.make as make
make.SCENE_CONFIG["enable_pcm"] = {pcm!r}
from hypertasr.config import DemoParams
from hypertasr.data.demos import generate_demos
for task in {tasks!r}:
    generate_demos(task, DemoParams(per_task=1, max_attempts=3), {str(out)!r} + "/" + task)
    print("clean", task, flush=True)
"""
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)


def test_trap_fires_with_pcm(trapped_lib, tmp_path):
    """ManiSkill's default contact generation (PCM) runs rcpps in box-box contacts: SIGILL."""
    r = _run_demos(trapped_lib, ["pick_cube"], tmp_path, pcm=True)
    assert r.returncode == -signal.SIGILL, (r.returncode, r.stderr[-2000:])


def test_no_approximate_instruction_in_any_task(trapped_lib, tmp_path):
    from hypertasr.sim.registry import TASKS

    r = _run_demos(trapped_lib, list(TASKS), tmp_path, pcm=False)
    clean = [line.split()[1] for line in r.stdout.splitlines() if line.startswith("clean ")]
    assert r.returncode == 0, (f"died with {r.returncode} after {clean} "
                               f"(-{int(signal.SIGILL)} = an approximate instruction ran):\n{r.stderr[-2000:]}")
    assert clean == list(TASKS)
