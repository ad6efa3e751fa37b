"""Atomic, checked file output: temporary file beside the target, flushed and renamed; umask-honouring modes."""

from __future__ import annotations

import errno
import hashlib
import os
import secrets
import shutil
import socket
import stat
from pathlib import Path
from typing import Any

from .safeio import file_kind

__all__ = ["TMP_TAG", "NAME_MAX", "tmp_stem", "check_output",
           "host_tag", "atomic_path", "write_text_atomic", "write_bytes_atomic", "tmp_name", "owner_tag",
           "pid_alive", "is_stale_tmp", "remove_stale_tmps", "mkdir_mode", "fsync_dir", "os_reason"]

#: Every temporary file or folder lincam writes has this in its name, followed by ``-<host>-<pid>-<random>``,
#: so a later run can tell its own stale temporaries (same host, dead process) from another writer's live ones.
TMP_TAG = ".lincam-tmp"


def host_tag() -> str:
    return "".join(c if c.isalnum() else "_" for c in socket.gethostname())[:64] or "host"


def owner_tag() -> str:
    """``<host>-<pid>``: who writes a temporary (host name with only letters, digits and ``_``)."""
    return f"{host_tag()}-{os.getpid()}"


#: Longest file name (bytes) most file systems take (``NAME_MAX``).
NAME_MAX = 255


def tmp_stem(name: str, suffix: str = "") -> str:
    """``name`` as it appears in its temporaries: itself, or, when ``.<name>.lincam-tmp-<host>-<pid>-<random>
    <suffix>`` would pass :data:`NAME_MAX` bytes (a pid takes up to 10 digits), its start and a hash of the whole,
    ``<start>~<8 hex>``, so that a target name of up to 255 bytes still has a temporary beside it."""
    room = NAME_MAX - len(f".{TMP_TAG}-{host_tag()}-{'0' * 10}-{'0' * 8}".encode()) - len(suffix.encode())
    if len(name.encode()) <= room:
        return name
    digest = hashlib.sha1(name.encode("utf-8", "surrogateescape")).hexdigest()[:8]
    keep = max(room - 9, 1)
    start = name.encode("utf-8", "surrogateescape")[:keep].decode("utf-8", "ignore")
    return f"{start}~{digest}"


def tmp_name(name: str, suffix: str = "") -> str:
    """A temporary name for ``name``: ``.<name>.lincam-tmp-<host>-<pid>-<random><suffix>`` (``name`` shortened
    by :func:`tmp_stem` where the whole would be too long for the file system)."""
    return f".{tmp_stem(name, suffix)}{TMP_TAG}-{owner_tag()}-{secrets.token_hex(4)}{suffix}"


def pid_alive(pid: int) -> bool:
    """Whether a process with this id exists on this machine."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, belongs to someone else
        return True
    return True


def is_stale_tmp(name: str) -> bool:
    """Whether ``name`` is a lincam temporary written on this host by a process that no longer runs."""
    i = name.find(TMP_TAG + "-")
    if i < 0:
        return False
    rest = name[i + len(TMP_TAG) + 1:]
    host = host_tag()
    if not rest.startswith(host + "-"):
        return False  # another machine's (or an older lincam's): never ours to judge
    pid_text = rest[len(host) + 1:].split("-", 1)[0]
    return pid_text.isdigit() and not pid_alive(int(pid_text))


def remove_stale_tmps(folder: str | os.PathLike, prefix: str = ".") -> list[Path]:
    """Remove the stale lincam temporaries (files or folders) in ``folder`` whose names start with ``prefix``.

    Only temporaries of this host whose writing process is gone are removed (see :func:`is_stale_tmp`);
    another live writer's temporaries are left alone. Returns the paths removed.
    """
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for n in names:
        if n.startswith(prefix) and is_stale_tmp(n):
            p = Path(folder) / n
            try:
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p)
                else:
                    p.unlink()
            except FileNotFoundError:
                pass  # another process removed it meanwhile
            except OSError:
                continue
            removed.append(p)
    return removed


def os_reason(e: OSError) -> str:
    """The OS reason of an error in words (``strerror``; never empty)."""
    return e.strerror or (os.strerror(e.errno) if e.errno else "") or str(e) or type(e).__name__


def _raise_write_error(path: Path, e: OSError) -> None:
    raise type(e)(e.errno or errno.EIO, f"cannot write {path}: {os_reason(e)}", str(path)) from None


def mkdir_mode(path: str | os.PathLike, *, parents: bool = True) -> None:
    """``mkdir -p`` with the umask-honouring mode (``0o777 & ~umask``); a clear error for a file in the way."""
    p = Path(path)
    try:
        p.mkdir(parents=parents, exist_ok=True)
    except FileExistsError:
        raise NotADirectoryError(errno.ENOTDIR, f"cannot create folder {p}: a file of that name is in the way",
                                 str(p)) from None
    except NotADirectoryError:
        raise NotADirectoryError(errno.ENOTDIR, f"cannot create folder {p}: a parent is a regular file",
                                 str(p)) from None
    except OSError as e:
        raise type(e)(e.errno, f"cannot create folder {p}: {os_reason(e)}", str(p)) from None


def fsync_dir(folder: str | os.PathLike) -> None:
    """Flush a folder's entries (after a rename) where the file system allows it."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _check_target(path: Path) -> None:
    """Refuse a target that is not a regular file or absent: a folder, a symbolic link (replacing it would
    cut the link; following it could write anywhere, ``/proc/self/fd/1`` included), a device, FIFO or socket
    (renaming over ``/dev/null`` would replace the node itself)."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    except OSError as e:
        _raise_write_error(path, e)
    if stat.S_ISREG(st.st_mode):
        return
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, f"cannot write {path}: it is a folder", str(path))
    if stat.S_ISLNK(st.st_mode):
        try:
            to = os.readlink(path)
        except OSError:
            to = "?"
        raise FileExistsError(errno.EEXIST, f"cannot write {path}: it is a symbolic link (to {to}); lincam replaces "
                              "only regular files: write to the link's target, or remove the link", str(path))
    raise FileExistsError(errno.EEXIST, f"cannot write {path}: it is {file_kind(st.st_mode)}, not a regular file; "
                          "lincam replaces only regular files", str(path))


def check_output(path: str | os.PathLike) -> None:
    """Refuse an output path before any work: a folder, symbolic link, device, FIFO or socket is in the way
    (see :func:`atomic_path`), or the name is empty.

    Raises
    ------
    OSError
        ``cannot write <path>: <why>``.
    """
    if str(path) == "":
        raise FileNotFoundError(errno.ENOENT, "cannot write '': an empty file name", "")
    _check_target(Path(path))


class atomic_path:  # noqa: N801 - used as a context manager like open()
    """Context manager yielding a temporary path beside ``path`` (same suffix, created empty with the mode a
    plain ``open()`` gives); on success it is flushed to disk and renamed over ``path``, on any error removed.

    The previous ``path`` stays intact until the rename. Stale temporaries of the same target left by a dead
    process of this host are removed on entry. ``check`` (a callable of the temporary path) runs before the
    rename and may raise to refuse the result.

    Only a regular file (or nothing) is replaced: a folder, a symbolic link, a device, a FIFO or a socket
    at ``path`` is refused with ``cannot write <path>: it is ...`` (on entry, and again just before the
    rename), so ``--out`` onto ``/dev/null`` or a link never replaces the node or the link.
    """

    def __init__(self, path: str | os.PathLike, *, parents: bool = True, check: Any = None) -> None:
        self.path = Path(path)
        self.parents = parents
        self.check = check

    def __enter__(self) -> Path:
        _check_target(self.path)
        if self.parents:
            mkdir_mode(self.path.parent)
        remove_stale_tmps(self.path.parent, prefix=f".{tmp_stem(self.path.stem, self.path.suffix)}{TMP_TAG}-")
        self.tmp = self.path.parent / tmp_name(self.path.stem, self.path.suffix)
        try:
            fd = os.open(self.tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies
        except OSError as e:
            _raise_write_error(self.path, e)
        os.close(fd)
        return self.tmp

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            try:
                if self.check is not None:
                    self.check(self.tmp)
                fd = os.open(self.tmp, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
                _check_target(self.path)
                os.replace(self.tmp, self.path)
            except BaseException as e:
                self._discard()
                if isinstance(e, OSError) and not str(e).startswith("cannot write"):
                    _raise_write_error(self.path, e)
                raise
            fsync_dir(self.path.parent)
        else:
            self._discard()

    def _discard(self) -> None:
        try:
            self.tmp.unlink()
        except FileNotFoundError:
            pass


def write_bytes_atomic(path: str | os.PathLike, data: bytes, *, parents: bool = True) -> None:
    """Write ``data`` to ``path`` atomically: every write checked, flushed before the rename.

    Raises
    ------
    OSError
        With the message ``cannot write <path>: <OS reason>``; ``path`` is left as it was and no temporary
        file remains.
    """
    with atomic_path(path, parents=parents) as tmp:
        try:
            with open(tmp, "wb") as f:
                f.write(data)
                f.flush()
        except OSError as e:
            _raise_write_error(Path(path), e)


def write_text_atomic(path: str | os.PathLike, text: str, *, parents: bool = True) -> None:
    """Write a UTF-8 text file atomically (see :func:`write_bytes_atomic`)."""
    write_bytes_atomic(path, text.encode("utf-8"), parents=parents)
