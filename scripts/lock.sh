#!/usr/bin/env bash
# `make lock`: regenerate requirements.lock on purpose, from a fresh virtual environment that
# installs what pyproject.toml asks for (torch first, as set-up does).  Commit the result and say
# why: the lock's hash enters the golden hash record (tests/golden/toy_hashes.json).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3.11}
tmp=$(mktemp -d)
had_build=$([ -e build ] && echo 1 || true)
trap 'rm -rf "$tmp"; [ -n "$had_build" ] || rm -rf build' EXIT  # pip's in-tree build folder
echo "[lock] resolving in a fresh venv ($tmp)"
$PY -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q --upgrade "pip<25" wheel
"$tmp/venv/bin/pip" install -q torch==2.13.0
"$tmp/venv/bin/pip" install -q ".[dev,cluster]"
{
  echo "# Every Python package of the environment, transitive ones included: set-up installs"
  echo "# exactly these (scripts/setup.sh).  Regenerate on purpose with \`make lock\`."
  "$tmp/venv/bin/pip" freeze --exclude-editable | grep -v -E '^(hypertasr|-e )'
} > requirements.lock
"$tmp/venv/bin/python" scripts/cuda_lock.py
echo "[lock] wrote requirements.lock ($(grep -vc '^#' requirements.lock) packages, sha256 $(sha256sum requirements.lock | cut -c1-12))"
