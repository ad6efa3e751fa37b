#!/usr/bin/env bash
# Run every test file alone, each in a random order with a cold Dr.Jit kernel cache (a fresh HOME), as a
# newcomer's first `pytest tests/test_x.py` would: a file that passes only after another one fails here.
# Usage: scripts/each_test_file.sh [pytest args...]; prints one line per file and exits 1 if any failed.
set -uo pipefail
cd "$(dirname "$0")/.."
failed=0
for f in tests/test_*.py; do
  home=$(mktemp -d)
  start=$(date +%s)
  if out=$(HOME="$home" .venv/bin/python -m pytest -q -p no:cacheprovider -p randomly "$f" "$@" 2>&1); then
    echo "ok    $f ($(( $(date +%s) - start )) s): $(echo "$out" | tail -n 1)"
  else
    failed=1
    echo "FAIL  $f ($(( $(date +%s) - start )) s): $(echo "$out" | grep -E '^(FAILED|ERROR)|randomly-seed' | head -5 | tr '\n' ' ')"
  fi
  rm -rf "$home"
done
exit $failed
