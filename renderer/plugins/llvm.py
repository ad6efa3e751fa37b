"""Check for a usable libLLVM before a Mitsuba LLVM variant is loaded (LLVM 15 aborts the process)."""

from __future__ import annotations

import glob
import hashlib
import json
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from ..errors import LLVMUnavailableError

__all__ = ["check_llvm", "llvm_status", "FIX"]

FIX = ("install LLVM >= 16 (Debian/Ubuntu: `apt-get install libllvm19`, or run `make setup`), or point "
       "DRJIT_LIBLLVM_PATH at a libLLVM-16..20 shared library; or render with --variant scalar_rgb (slow)")

_PROBE = """
import drjit as dr, mitsuba as mi
mi.set_variant('llvm_ad_rgb')
x = mi.Float([1.0, 2.0, 3.0])
y = dr.minimum(x, 2.5) + dr.fma(x, x, 1.0)
dr.eval(y)
print('LINCAM-LLVM-OK', y)
"""


def _fingerprint() -> str:
    libs = []
    for pattern in ("/usr/lib/*/libLLVM*.so*", "/usr/lib/libLLVM*.so*", "/usr/lib/llvm-*/lib/libLLVM*.so*",
                    "/usr/local/lib/libLLVM*.so*"):
        for p in glob.glob(pattern):
            try:
                libs.append(f"{p}:{os.stat(p).st_mtime_ns}")
            except OSError:
                pass
    try:
        ver = metadata.version("drjit")  # not `import drjit`: that would initialise the backend here
    except metadata.PackageNotFoundError:
        ver = "?"
    key = json.dumps([sorted(libs), os.environ.get("DRJIT_LIBLLVM_PATH", ""), ver, sys.executable])
    return hashlib.sha256(key.encode()).hexdigest()[:16]


def _cache_file() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "lincam" / "llvm-check.json"


def llvm_status(use_cache: bool = True) -> tuple[bool, str]:
    """(usable, detail): run a tiny LLVM kernel in a subprocess, so an abort cannot kill the caller.

    The answer is cached per set of installed libLLVM files, ``DRJIT_LIBLLVM_PATH`` and Dr.Jit version.
    """
    fp = _fingerprint()
    cache = _cache_file()
    if use_cache:
        try:
            data = json.loads(cache.read_text())
            if data.get("fingerprint") == fp:
                return bool(data["ok"]), str(data["detail"])
        except (OSError, ValueError, KeyError):
            pass
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120)
        out = res.stdout + res.stderr
        ok = res.returncode == 0 and "LINCAM-LLVM-OK" in res.stdout
    except subprocess.TimeoutExpired:
        ok, out, res = False, "the LLVM probe timed out", None
    if ok:
        detail = "libLLVM works"
    elif "could not be found" in out or "too old" in out.lower():
        detail = ("no usable libLLVM was found (Dr.Jit refuses LLVM < 16; found only "
                  f"{_installed() or 'none'})")
    elif (res is not None and res.returncode < 0) or "Cannot select" in out:
        detail = f"the LLVM backend aborted the process (LLVM 15 does this; found {_installed() or 'none'})"
    else:
        tail = out.strip().splitlines()[-1:] or ["no output"]
        detail = f"the LLVM backend failed: {tail[0][:300]}"
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps({"fingerprint": fp, "ok": ok, "detail": detail}))
    except OSError:
        pass
    return ok, detail


def _installed() -> str:
    names = sorted({os.path.basename(p) for p in glob.glob("/usr/lib/*/libLLVM*.so*")})
    return ", ".join(names)


def check_llvm(use_cache: bool = True) -> None:
    """Raise :class:`LLVMUnavailableError` with the fix when Mitsuba's LLVM variants cannot run here."""
    ok, detail = llvm_status(use_cache)
    if not ok:
        raise LLVMUnavailableError(f"Mitsuba's LLVM variants need a system libLLVM >= 16: {detail}. Fix: {FIX}")
