#!/usr/bin/env bash
# Every test, on both cores (`make test`).
#
# The toy-pipeline hash check (tests/e2e, about 35 min) runs its DVC stages one at a time, and
# most of them keep one core busy, so it runs in the background beside the rest of the suite
# rather than after it.  Each pytest gets its own --basetemp.  The e2e output is printed when it
# ends; the script fails when either part fails.  Extra arguments go to both pytest runs.
set -uo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/hypertasr-test.XXXXXX")
log="$tmp/e2e.log"

"$PY" -m pytest -q -p no:cacheprovider --basetemp "$tmp/e2e" -m e2e "$@" tests >"$log" 2>&1 &
e2e=$!
trap 'kill "$e2e" 2>/dev/null; wait "$e2e" 2>/dev/null; exit 130' INT TERM

echo "== tests/e2e started in the background (log: $log)"
"$PY" -m pytest -q -p no:cacheprovider --basetemp "$tmp/rest" -m "not e2e" "$@" tests
rest=$?

echo "== waiting for tests/e2e"
wait "$e2e"
e2e_rc=$?
trap - INT TERM
echo "== tests/e2e (ran beside the rest; exit $e2e_rc)"
cat "$log"
echo "== exit codes: the rest $rest, tests/e2e $e2e_rc"
[ "$rest" -eq 0 ] && [ "$e2e_rc" -eq 0 ]
