"""The pair transaction of a stereo dataset folder: one writer at a time (:class:`DatasetLock`), each pair
written into a temporary folder, checked, given a complete-marker and renamed into place
(:func:`_finalize_pair`), so that a pair folder is whole or absent (:func:`pair_state`); a rerun takes the
complete pairs back and removes the rest (:func:`_resume`, :func:`_remove_leftovers`).
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import socket
import stat
import time
from pathlib import Path
from typing import Any

from cameras.atomic import TMP_TAG, fsync_dir, is_stale_tmp, owner_tag, remove_stale_tmps
from cameras.camfile import read_data_file, write_text_atomic
from cameras.safeio import load_npz

from ...errors import DatasetBusyError, RendererError
from .plan import _SAME_SETTINGS, StereoSettings, pair_plan

__all__ = ["FORMAT", "FORMAT_VERSION", "LOCK_NAME", "COMPLETE_NAME", "PAIR_FILES", "PAIR_ID", "ENTRY_KEYS",
           "DatasetLock", "pair_state"]

FORMAT = "lincam-stereo"
FORMAT_VERSION = 5
#: Versions a run extends: version 5 added oblique pairs rectified by resampling (their own files) and plans mixed
#: rectified pairs anew (a pencil camera's twist raised; nearer slits for a two-slit camera no draw makes
#: matchable); every other pair is written as version 4 wrote it, so a version 4 dataset without mixed rectified
#: pairs is extended.
EXTENDED_VERSIONS = (4, 5)
#: The writer's lock file in a dataset folder (holds the owner's pid, host, start time and command).
LOCK_NAME = "dataset.lock"
#: Written last into a pair's temporary folder, before the rename: its manifest entry, the settings that made
#: it and every file's size. A pair folder without it (or whose files disagree with it) is not complete.
COMPLETE_NAME = "complete.json"
#: The files of every pair (``epipolar.png`` too when the pair has matches).
PAIR_FILES = ("im0.exr", "im1.exr", "im0.png", "im1.png", "cam0.json", "cam1.json", "matches.npz",
              "epipolar.json", "mask0nocc.png", "gt0.exr", "gt1.exr", "depth0.pfm", "depth1.pfm", "status0.png",
              "status1.png")
#: A pair folder's name: ``pair_`` and its index, at least four digits (``pair_0000``).
PAIR_ID = re.compile(r"pair_\d{4,}")
#: The keys of a pair's manifest entry.
ENTRY_KEYS = ("id", "scene", "kinds", "seed", "split", "matches", "rectification", "free_space")


def _entry(e: dict[str, Any], pid: str) -> dict[str, Any]:
    """A manifest entry taken from a pair folder: its known keys only, its id the folder's own name."""
    return dict({k: e[k] for k in ENTRY_KEYS if k in e}, id=pid)


def _pair_tmpdir(outp: Path, pid: str) -> Path:
    """A new temporary folder for pair ``pid`` (umask-honouring mode), named after its writer (host, pid)."""
    for _ in range(100):
        tmp = outp / f".tmp-{pid}{TMP_TAG}-{owner_tag()}-{os.urandom(4).hex()}"
        try:
            tmp.mkdir(0o777)
        except FileExistsError:
            continue
        except OSError as e:
            raise type(e)(e.errno, f"cannot create a folder in {outp}: {e.strerror}", str(outp)) from None
        return tmp
    raise RendererError(f"{outp}: cannot create a temporary pair folder")  # pragma: no cover


def _finalize_pair(tmp: Path, final: Path, entry: dict[str, Any], settings: StereoSettings) -> bool:
    """Check that ``tmp`` holds a whole pair, write its complete-marker, flush and rename it to ``final``.

    Returns False (and removes ``tmp``) when another writer's pair is already in place.

    Raises
    ------
    RendererError
        A file is missing or empty (e.g. the temporary folder was removed under this writer).
    """
    need = PAIR_FILES + (("epipolar.png",) if entry.get("matches") else ())
    if settings.rectified:
        need += ("disp0.pfm", "calib.txt")
    if settings.rays:
        need += ("rays0.npz", "rays1.npz")
    if settings.flow:
        need += ("flow0.flo", "flow1.flo")
    files = {}
    for name in need:
        try:
            files[name] = (tmp / name).stat().st_size
        except OSError:
            files[name] = 0
    for extra in sorted(tmp.iterdir()):  # optional files (calib{v}.json of pinhole views) are recorded too
        if extra.is_file() and extra.name not in files:
            files[extra.name] = extra.stat().st_size
    bad = sorted(n for n, size in files.items() if size == 0)
    if bad:
        raise RendererError(f"{final.name}: the temporary folder {tmp.name} lost files ({', '.join(bad)}); "
                            "was it removed by another program?")
    for name in files:
        fd = os.open(tmp / name, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    record = {"entry": entry, "settings": settings.same_settings(), "files": files}
    write_text_atomic(tmp / COMPLETE_NAME, json.dumps(record, indent=1) + "\n", parents=False)
    fsync_dir(tmp)
    if final.is_dir():
        shutil.rmtree(tmp, ignore_errors=True)
        return False
    try:
        os.rename(tmp, final)
    except OSError as e:
        if e.errno in (errno.EEXIST, errno.ENOTEMPTY):
            shutil.rmtree(tmp, ignore_errors=True)
            return False
        raise
    fsync_dir(final.parent)
    return True


def pair_state(folder: str | os.PathLike) -> tuple[str, Any]:
    """Whether a pair folder is whole: ``("complete", record)``, ``("legacy", None)`` (all files, written by
    a lincam without complete-markers), ``("absent", None)`` or ``("incomplete", reason)``."""
    f = Path(folder)
    try:
        st = os.lstat(f)
    except OSError:
        return "absent", None
    if stat.S_ISLNK(st.st_mode):
        return "incomplete", "a symbolic link, not a pair folder"
    if not stat.S_ISDIR(st.st_mode):
        return "absent", None

    def regular(name: str) -> os.stat_result | None:
        try:
            s = os.lstat(f / name)
        except OSError:
            return None
        return s if stat.S_ISREG(s.st_mode) else None

    marker = f / COMPLETE_NAME
    if os.path.lexists(marker):
        try:
            rec = read_data_file(marker, COMPLETE_NAME, RendererError, follow_symlinks=False)
            files, entry = rec["files"], rec["entry"]
            if not isinstance(files, dict) or not isinstance(entry, dict) or entry.get("id") != f.name:
                raise TypeError("not a complete-marker of this pair")
            if any(not isinstance(n, str) or "/" in n or n in ("", ".", "..") for n in files):
                raise TypeError("a file name outside the pair folder")
            wrong = [n for n, size in files.items() if (r := regular(n)) is None or r.st_size != size]
        except (RendererError, KeyError, TypeError, AttributeError):
            return "incomplete", f"unreadable {COMPLETE_NAME}"
        if wrong:
            return "incomplete", f"missing or changed: {', '.join(sorted(wrong))}"
        return "complete", rec
    missing = [n for n in PAIR_FILES if (r := regular(n)) is None or r.st_size == 0]
    if missing:
        return "incomplete", f"missing: {', '.join(missing)}"
    return "legacy", None


class DatasetLock:
    """The one-writer lock of a dataset folder: an exclusive lock on ``dataset.lock`` (``filelock.FileLock``:
    ``flock`` on POSIX; the file is kept, never followed through a link).

    The kernel drops the lock when its owner dies (kill -9, crash, reboot), so a dead owner's dataset is
    taken over without any guessing; a live owner's is refused with a :class:`DatasetBusyError` naming its
    pid, host, start time and command (which the owner writes into the file when it takes the lock; filelock
    leaves an existing file's text alone, so a refused writer can read it).
    """

    def __init__(self, folder: str | os.PathLike, command: str = "") -> None:
        self.path = Path(folder) / LOCK_NAME
        self.command = command
        self.fd: int | None = None
        self._lock: Any = None  # a filelock.FileLock while held

    def _claim(self, fd: int) -> None:
        """filelock's ``on_acquired``: only a regular file is the lock; write this owner's record into it."""
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise _LockError(errno.EEXIST, f"cannot create {self.path}: it is not a regular file", str(self.path))
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": self.command}
        data = (json.dumps(info) + "\n").encode()
        try:  # over the previous owner's text, then cut: reuses its block (works on a full disk too)
            os.pwrite(fd, data, 0)
            os.ftruncate(fd, len(data))
        except OSError as e:
            raise _LockError(e.errno, f"cannot write {self.path}: {e.strerror}", str(self.path)) from None
        self.fd = fd

    def _owner(self) -> str:
        """The live owner in words, from the record it wrote (read without following a link)."""
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY)
            try:
                owner = os.pread(fd, 4096, 0)
            finally:
                os.close(fd)
            o = json.loads(owner.decode() or "{}")
            return (f"pid {o.get('pid')} on {o.get('host')} since {o.get('started')}"
                    + (f" ({o['command']})" if o.get("command") else ""))
        except (OSError, ValueError, UnicodeDecodeError, AttributeError):
            return "another process"

    def __enter__(self) -> DatasetLock:
        folder = self.path.parent
        if not folder.is_dir():  # filelock would create the folder; a lock never does
            code = errno.ENOTDIR if os.path.lexists(folder) else errno.ENOENT
            raise OSError(code, f"cannot create {self.path}: {os.strerror(code)}", str(self.path))
        import filelock  # deferred: 50 ms, only a dataset writer needs it

        # no soft fallback (it deletes its file); never through a link (O_NOFOLLOW: it would lock and overwrite
        # the link's target); timeout 0: a second writer is refused at once, not queued
        lock = filelock.FileLock(str(self.path), timeout=0, preserve_lock_file=True, on_acquired=self._claim,
                                 thread_local=False, fallback_to_soft=False)
        try:
            lock.acquire()
        except filelock.Timeout:
            raise DatasetBusyError(f"{folder}: dataset is being written by {self._owner()}; wait for it to "
                                   "finish (or stop it) and rerun, or use another --out") from None
        except _LockError as e:  # as the OSError subclass of its errno (FileExistsError, ...), as before filelock
            raise OSError(e.errno, e.strerror, e.filename) from None
        except OSError as e:
            if e.errno == errno.ELOOP:
                raise FileExistsError(errno.EEXIST, f"cannot create {self.path}: it is a symbolic link; a dataset's "
                                      "lock is a regular file (remove the link)", str(self.path)) from None
            raise type(e)(e.errno, f"cannot create {self.path}: {e.strerror}", str(self.path)) from None
        self._lock = lock
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._lock is not None:  # the owner text stays; it is read only while someone holds the lock
            self._lock.release()  # releases the lock and closes the file
            self._lock = None
            self.fd = None


class _LockError(OSError):
    """An error of :meth:`DatasetLock._claim` (the file taken is no regular file, or cannot be written), raised
    through filelock (which releases the lock) with its message unchanged."""


def _remove_leftovers(outp: Path) -> None:
    """Remove stale temporary pair folders: this host's, of processes that are gone (never a live writer's);
    folders of an older lincam (no writer in the name) when untouched for a day."""
    remove_stale_tmps(outp, prefix=".tmp-")
    for p in outp.glob(".tmp-*"):
        if TMP_TAG not in p.name and not is_stale_tmp(p.name):
            try:
                if time.time() - p.stat().st_mtime > 86400:
                    shutil.rmtree(p, ignore_errors=True)
            except OSError:
                pass


def _resume(outp: Path, settings: StereoSettings, stream: Any) -> dict[str, dict]:
    """The manifest entries of the complete pairs already in ``outp``, rebuilt from the pair folders.

    Refuses other settings than those of the existing dataset (from ``dataset.json`` or, without it, the
    pairs' complete-markers), and ``pairs`` fewer than the dataset has. Incomplete pair folders are removed
    (the caller holds the dataset lock; other writers only ever rename complete folders into place).
    """
    mpath = outp / "dataset.json"
    now = settings.same_settings()
    old_entries: dict[str, dict] = {}
    if mpath.exists():
        old = read_data_file(mpath, "dataset manifest", RendererError)
        if not isinstance(old, dict) or old.get("format") != FORMAT or not isinstance(old.get("settings"), dict):
            raise RendererError(f"{mpath}: not a lincam stereo manifest (expected format {FORMAT!r}); remove it "
                                "to rebuild it from the pair folders, or use a new --out")
        if old.get("version") not in EXTENDED_VERSIONS:
            raise RendererError(f"{outp}: a dataset of format version {old.get('version')}, this lincam writes "
                                f"version {FORMAT_VERSION} and extends versions "
                                f"{', '.join(map(str, EXTENDED_VERSIONS))} (pairs planned with rays in free space); "
                                "use a new --out")
        if old.get("version") != FORMAT_VERSION and settings.rectified and any(a != b for a, b in settings.pair_kinds):
            raise RendererError(f"{outp}: a dataset of format version {old.get('version')} with mixed rectified "
                                f"pairs; version {FORMAT_VERSION} plans those anew (a pencil camera's twist, nearer "
                                "slits), so its next pairs would not be planned as its first; use a new --out")
        prev = {k: old["settings"].get(k) for k in _SAME_SETTINGS}
        if prev != now:
            diff = {k: prev[k] for k in _SAME_SETTINGS if prev[k] != now[k]}
            raise RendererError(f"{outp}: an existing dataset with other settings ({diff}, now "
                                f"{ {k: now[k] for k in diff} }); use a new --out")
        old_entries = {p["id"]: p for p in old.get("pairs", []) if isinstance(p, dict) and "id" in p}
    entries: dict[str, dict] = {}
    ids = set()
    for f in sorted(outp.glob("pair_*")):
        if not PAIR_ID.fullmatch(f.name) or f.name != f"pair_{int(f.name[5:]):04d}":
            continue
        if os.path.islink(f):  # never followed: the link goes, whatever it points to stays
            print(f"{f.name}: a symbolic link, not a pair folder; removed to be made again", file=stream, flush=True)
            f.unlink()
            continue
        if not f.is_dir():
            continue
        state, info = pair_state(f)
        if state == "incomplete":
            print(f"{f.name}: incomplete ({info}), removed to be made again", file=stream, flush=True)
            shutil.rmtree(f)
            continue
        if state == "complete":
            prev = {k: info.get("settings", {}).get(k) for k in _SAME_SETTINGS}
            if prev != now:
                raise RendererError(f"{f}: a pair made with other settings ({prev}); use a new --out")
            entries[f.name] = _entry(info["entry"], f.name)
        else:  # legacy: complete files, no marker (an older lincam); take the entry from the manifest
            i = int(f.name[5:])
            e = old_entries.get(f.name) or pair_plan(settings, i)
            if "matches" not in e:
                W, H = settings.width, settings.height
                z = load_npz(f / "matches.npz", "matches file", 24 * W * H, RendererError,
                             max_file_bytes=6 * (24 * W * H + 4096) + 2**16, follow_symlinks=False)
                e = dict(e, matches=int(len(z.get("px0", ()))))
            entries[f.name] = _entry(e, f.name)
        ids.add(int(f.name[5:]))
    if ids and max(ids) >= settings.pairs:
        raise RendererError(f"{outp}: the dataset has {max(ids) + 1} pairs, more than --pairs {settings.pairs}; "
                            f"pass --pairs {max(ids) + 1} or more, or use a new --out")
    return entries
