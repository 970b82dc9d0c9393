#!/usr/bin/env bash
# Idempotent set-up: apt packages for software Vulkan, a virtual environment,
# torch first, then every package at the version the lock names, then the
# project itself (no dependency resolution).  Quick when everything is in place.
#
# TORCH=cpu|cuda|auto (default auto): which torch build.  auto is cuda when an NVIDIA GPU
# answers `nvidia-smi -L`.  cpu installs requirements.lock; cuda installs requirements-cuda.lock
# (the same pins with torch's CUDA build from PyPI).  Switching rebuilds the environment's packages.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${VENV:-.venv}
PY=${PYTHON:-python3.11}
STAMP="$VENV/.setup-stamp"
TORCH=${TORCH:-auto}
if [ "$TORCH" = auto ]; then
  if command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L >/dev/null 2>&1; then TORCH=cuda; else TORCH=cpu; fi
fi
case "$TORCH" in
  cpu) LOCK=requirements.lock; PIP_SRC=() ;;
  # PyPI alone: the CPU wheel in a local wheel folder would satisfy torch==X as well.
  cuda) LOCK=requirements-cuda.lock; PIP_SRC=(--isolated)
        [ -f /etc/ssl/certs/ca-certificates.crt ] && PIP_SRC+=(--cert /etc/ssl/certs/ca-certificates.crt) ;;
  *) echo "[setup] TORCH must be cpu, cuda or auto, got '$TORCH'" >&2; exit 2 ;;
esac

need_apt() {
  command -v vulkaninfo >/dev/null 2>&1 || return 0
  dpkg -s mesa-vulkan-drivers >/dev/null 2>&1 || return 0
  local v
  v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers)
  dpkg --compare-versions "$v" ge 24.3 || return 0
  command -v chromium >/dev/null 2>&1 || return 0
  return 1
}

if need_apt; then
  echo "[setup] installing apt packages (software Vulkan, Mesa >= 24.3, chromium)"
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  debver=$(cut -d. -f1 /etc/debian_version)
  target=()
  if [ "$debver" = 12 ]; then
    if ! grep -rqs bookworm-backports /etc/apt/sources.list /etc/apt/sources.list.d/; then
      echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
    fi
    target=(-t bookworm-backports)
  fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${target[@]}" mesa-vulkan-drivers libvulkan1 >/dev/null
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq vulkan-tools libegl1 libgl1 chromium fonts-dejavu-core >/dev/null
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating virtual environment $VENV"
  $PY -m venv "$VENV"
fi

hash_inputs=$(cat pyproject.toml "$LOCK" scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$hash_inputs" ]; then
  exit 0
fi
echo "[setup] installing python packages ($LOCK: torch for $TORCH)"
"$VENV/bin/pip" install -q --upgrade "pip<25" wheel
# torch first, so nothing pulls another build; then the lock, then the project without resolving.
"$VENV/bin/pip" "${PIP_SRC[@]}" install -q "$(grep -E '^torch==' "$LOCK")"
"$VENV/bin/pip" "${PIP_SRC[@]}" install -q -r "$LOCK"
"$VENV/bin/pip" install -q --no-deps -e .
"$VENV/bin/pip" check
echo "$hash_inputs" > "$STAMP"
echo "[setup] done"
