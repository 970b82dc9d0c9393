"""Write requirements-cuda.lock: requirements.lock with torch's CUDA build from PyPI and the CUDA
packages it pulls in, pinned.  ``make lock`` runs it after writing requirements.lock; set-up
installs it when an NVIDIA GPU is present or on request (``make setup TORCH=cuda``).

Every other package keeps the CPU lock's pin, so the two environments differ in torch's build only.
The resolution asks PyPI alone (``pip --isolated``: no local wheel folders, whose CPU torch would
satisfy ``torch==X`` too) for metadata, with ``--dry-run``: nothing is downloaded but metadata.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEADER = ("# requirements.lock with torch's CUDA build (scripts/cuda_lock.py, run by `make lock`): set-up\n"
          "# installs it when an NVIDIA GPU is present or with `make setup TORCH=cuda`.\n")


def _name(line: str) -> str:
    return re.split(r"[=<>!~ ]", line, maxsplit=1)[0].lower().replace("_", "-")


def cuda_lock(cpu_lock: str, index: str, cert: str | None) -> str:
    pins = [ln for ln in cpu_lock.splitlines() if ln and not ln.startswith("#")]
    torch_pin = next(ln for ln in pins if _name(ln) == "torch")
    version = torch_pin.split("==", 1)[1].split("+", 1)[0]
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report.json"
        cmd = [sys.executable, "-m", "pip", "--isolated", "install", "--dry-run", "--ignore-installed", "-q",
               "--report", str(report), "--index-url", index, f"torch=={version}"]
        if cert:
            cmd += ["--cert", cert]
        subprocess.run(cmd, check=True)
        resolved = {_name(i["metadata"]["name"]): f"{i['metadata']['name']}=={i['metadata']['version']}"
                    for i in json.loads(report.read_text())["install"]}
    if "+" in resolved["torch"]:
        raise SystemExit(f"resolved {resolved['torch']}, not a CUDA build: is {index} PyPI?")
    kept = {_name(ln): ln for ln in pins}
    kept["torch"] = resolved["torch"]
    for name, pin in resolved.items():
        if name not in ("pip", "setuptools", "wheel"):  # as in the CPU lock (pip freeze leaves them out)
            kept.setdefault(name, pin)  # the CUDA runtime packages; the rest keep the CPU lock's pins
    return HEADER + "".join(f"{kept[n]}\n" for n in sorted(kept))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lock", type=Path, default=ROOT / "requirements.lock")
    ap.add_argument("--out", type=Path, default=ROOT / "requirements-cuda.lock")
    ap.add_argument("--index", default="https://pypi.org/simple")
    ap.add_argument("--cert", default="/etc/ssl/certs/ca-certificates.crt" if Path(
        "/etc/ssl/certs/ca-certificates.crt").is_file() else None)
    args = ap.parse_args()
    args.out.write_text(cuda_lock(args.lock.read_text(), args.index, args.cert))
    print(f"[lock] wrote {args.out.name}")


if __name__ == "__main__":
    main()
