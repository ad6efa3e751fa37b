"""Bounded reads of input files: only a regular file within a stated size is read, anything else refused in one
line before it can block, grow without end or lead elsewhere.

Every file lincam reads (camera, settings, suite, batch, manifest and mosaic files; XML scenes and images,
which Mitsuba and OpenImageIO open themselves, through :func:`check_input`; ``.npz`` arrays through
:func:`load_npz`) goes through here. A device (``/dev/zero``, ``/dev/urandom``), a FIFO, a socket or a
folder is refused from its ``stat`` without being opened (opening some devices has effects); the file is
then opened with ``O_NONBLOCK | O_NOCTTY`` and checked again on the open descriptor (``fstat``), so a path
swapped in between cannot block either. A size bound is checked against ``st_size`` and again while
reading (a file that grows meanwhile is refused, never read to its end). With ``follow_symlinks=False`` a
symbolic link is refused too (``O_NOFOLLOW``): the loader of a dataset someone else made reads only what
lies inside it.
"""

from __future__ import annotations

import errno
import io
import os
import stat
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["InputFileError", "MAX_DATA_FILE", "MAX_IMAGE_FILE", "MAX_XML_FILE", "file_kind", "check_input",
           "read_input", "load_npz"]

#: Largest settings file (camera, batch, suite, mosaic, config, manifest) read, in bytes.
MAX_DATA_FILE = 64 * 2**20
#: Largest image or XML scene file handed to OpenImageIO or Mitsuba, in bytes (a 16k x 16k float32 RGBA EXR
#: with 8 AOV channels is ~12 GiB uncompressed; sparse or device files of any size are refused).
MAX_IMAGE_FILE = 16 * 2**30

#: Largest Mitsuba XML scene file handed to Mitsuba's parser, in bytes.
MAX_XML_FILE = 2**30


class InputFileError(ValueError):
    """An input file that is not a regular file, too large, unreadable or malformed; the message names it."""


def file_kind(mode: int) -> str:
    """What a ``st_mode`` is, in words (``"a character device"``, ``"a named pipe (FIFO)"``, ...)."""
    for test, words in ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
                        (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a named pipe (FIFO)"),
                        (stat.S_ISSOCK, "a socket"), (stat.S_ISLNK, "a symbolic link"),
                        (stat.S_ISREG, "a regular file")):
        if test(mode):
            return words
    return "not a regular file"


def _reason(e: OSError) -> str:
    return e.strerror or (os.strerror(e.errno) if e.errno else "") or str(e) or type(e).__name__


def _refuse(p: Path, what: str, st: os.stat_result, error: type[Exception]) -> None:
    raise error(f"{what} {str(p)!r}: {file_kind(st.st_mode)}, not a regular file; give a regular file")


def check_input(path: str | os.PathLike, what: str = "input file", max_bytes: int = MAX_DATA_FILE,
                error: type[Exception] = InputFileError, *, follow_symlinks: bool = True) -> os.stat_result:
    """Check that ``path`` is a readable regular file of at most ``max_bytes`` without reading it (for paths
    that a library opens itself); returns its ``stat``.

    Raises
    ------
    error
        ``<what> '<path>': ...``: missing or unreadable, not a regular file (device, FIFO, socket, folder; a
        symbolic link when not ``follow_symlinks``), or larger than ``max_bytes``.
    """
    p = Path(path)
    try:
        st = os.stat(p, follow_symlinks=follow_symlinks)
    except FileNotFoundError:
        raise error(f"{what} {str(p)!r}: cannot read it (no such file)") from None
    except OSError as e:
        raise error(f"{what} {str(p)!r}: cannot read it ({_reason(e)})") from None
    if not stat.S_ISREG(st.st_mode):
        _refuse(p, what, st, error)
    if st.st_size > max_bytes:
        raise error(f"{what} {str(p)!r}: {st.st_size} bytes, more than a {what} can be ({max_bytes})")
    return st


def read_input(path: str | os.PathLike, what: str = "input file", max_bytes: int = MAX_DATA_FILE,
               error: type[Exception] = InputFileError, *, follow_symlinks: bool = True) -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them (see :func:`check_input`).

    The file is opened only after ``stat`` says it is a regular file, with ``O_NONBLOCK`` (a FIFO swapped in
    cannot block the open), checked again with ``fstat`` on the descriptor, and read to at most
    ``max_bytes + 1`` bytes: a file that grows past the bound while being read is refused.
    """
    p = Path(path)
    check_input(p, what, max_bytes, error, follow_symlinks=follow_symlinks)
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    if not follow_symlinks:
        flags |= getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(p, flags)
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise error(f"{what} {str(p)!r}: a symbolic link, not a regular file; give a regular file") from None
        raise error(f"{what} {str(p)!r}: cannot read it ({_reason(e)})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            _refuse(p, what, st, error)
        os.set_blocking(fd, True)
        chunks, n = [], 0
        while n <= max_bytes:
            b = os.read(fd, min(1 << 20, max_bytes + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
    except OSError as e:
        raise error(f"{what} {str(p)!r}: cannot read it ({_reason(e)})") from None
    finally:
        os.close(fd)
    if n > max_bytes:
        raise error(f"{what} {str(p)!r}: more than {max_bytes} bytes (it grew while being read)")
    return b"".join(chunks)


def load_npz(path: str | os.PathLike, what: str = "array file", max_array_bytes: int = 2**30,
             error: type[Exception] = InputFileError, *, max_file_bytes: int | None = None,
             follow_symlinks: bool = True) -> dict[str, np.ndarray]:
    """The arrays of a ``.npz`` file (``numpy.savez``), each bounded before it is allocated.

    Every member must be a ``.npy`` array of a plain dtype (no pickled objects) whose size, from its header,
    is at most ``max_array_bytes`` and agrees with the member's size in the zip directory: a zip bomb (a small
    file that inflates to gigabytes) or a header claiming a huge shape is refused before any allocation.

    Raises
    ------
    error
        Naming the file and the member.
    """
    p = Path(path)
    limit = max_file_bytes if max_file_bytes is not None else 16 * max_array_bytes + 2**20
    check_input(p, what, limit, error, follow_symlinks=follow_symlinks)
    data = read_input(p, what, limit, error, follow_symlinks=follow_symlinks)
    out: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            for info in zf.infolist():
                name = info.filename
                key = name[:-4] if name.endswith(".npy") else name
                if info.file_size > max_array_bytes + 4096:
                    raise error(f"{what} {str(p)!r}: member {name!r} inflates to {info.file_size} bytes, more than "
                                f"{max_array_bytes + 4096}")
                with zf.open(info) as f:
                    version = np.lib.format.read_magic(f)
                    if version == (1, 0):
                        shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
                    elif version == (2, 0):
                        shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
                    else:
                        raise error(f"{what} {str(p)!r}: member {name!r} is a .npy of version {version}, not 1.0 "
                                    "or 2.0")
                    if dtype.hasobject:
                        raise error(f"{what} {str(p)!r}: member {name!r} holds Python objects (pickled data)")
                    nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
                    if nbytes > max_array_bytes or nbytes > info.file_size:
                        raise error(f"{what} {str(p)!r}: member {name!r} claims shape {shape} of {dtype} "
                                    f"({nbytes} bytes; the member holds {info.file_size}, at most "
                                    f"{max_array_bytes} allowed)")
                    raw = f.read(nbytes + 1)
                if len(raw) != nbytes:
                    raise error(f"{what} {str(p)!r}: member {name!r} has {len(raw)} bytes of data, its header "
                                f"says {nbytes}")
                a = np.frombuffer(raw, dtype=dtype)
                out[key] = (a.reshape(shape[::-1]).T if fortran else a.reshape(shape)).copy()
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError, OSError, NotImplementedError,
            RuntimeError) as e:
        if isinstance(e, error):
            raise
        raise error(f"{what} {str(p)!r}: not a readable .npz file ({e})") from None
    return out
