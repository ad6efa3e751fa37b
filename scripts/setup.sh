#!/usr/bin/env bash
# Set up lincam on a fresh Debian machine: system libLLVM (>= 16) for Mitsuba's LLVM variants,
# a virtual environment at .venv/ and the package with its test extras. Idempotent: a second run
# only checks (no apt, no pip) unless pyproject.toml changed.
set -euo pipefail
cd "$(dirname "$0")/.."

have_llvm() {
  [ -n "${DRJIT_LIBLLVM_PATH:-}" ] && [ -f "$DRJIT_LIBLLVM_PATH" ] && return 0
  ldconfig -p 2>/dev/null | grep -Eq 'libLLVM(-|\.so\.)(1[6-9]|2[0-9])' && return 0
  ls /usr/lib/*/libLLVM-1[6-9]*.so* /usr/lib/*/libLLVM-2[0-9]*.so* /usr/lib/*/libLLVM.so.1[6-9]* >/dev/null 2>&1
}

if ! have_llvm; then
  echo "setup: no libLLVM >= 16 found (Dr.Jit's LLVM backend refuses 14 and aborts with 15); installing libllvm19"
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19 >/dev/null
  elif command -v sudo >/dev/null && command -v apt-get >/dev/null; then
    sudo apt-get update -qq
    sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19 >/dev/null
  else
    echo "setup: cannot install libllvm19 here; install LLVM >= 16 and set DRJIT_LIBLLVM_PATH" >&2
    exit 1
  fi
fi

PY=${PYTHON:-python3}
stamp=.venv/.lincam-installed
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$PY" -m venv .venv
fi
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "setup: installing lincam and its test extras into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e '.[test]'
  touch "$stamp"
fi
