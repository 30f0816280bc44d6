"""Files, safely: atomic writes (a temporary name in the target folder, fsync, rename;
stale temporaries of dead writers removed), text that may be gzipped, and the checks of
a command's output and input paths."""

from __future__ import annotations

import contextlib
import fcntl
import gzip
import io
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

__all__ = ["atomic_write", "check_input_file", "check_output_path", "open_text"]


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[io.IOBase]:
    """Open a temporary sibling of ``path`` for writing; rename it onto ``path`` on success.

    A ``.gz`` path is written gzip-compressed (deterministically: no time stamp).  The
    file is on the disk before the rename and the rename is on the disk after it (fsync
    of the file and of its folder), so "whole or absent" holds after a power loss too.
    The writer holds a lock on its temporary file; a temporary file of ``path`` whose
    writer has died (killed, the machine lost) is removed by the next write of ``path``.
    An OS error while writing (a full disk) names ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_dead_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=_TMP_SUFFIX, dir=path.parent)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # alive while locked
        # mkstemp creates the file 0600; give it the mode a plain open() would (umask applied)
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        raw = os.fdopen(fd, "wb", closefd=False)
        try:
            if path.suffix == ".gz":
                gz = gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0, compresslevel=1)
                f = io.TextIOWrapper(gz, encoding="utf-8", newline="") if "b" not in mode else gz
                try:
                    yield f
                finally:
                    f.close()
                    if f is not gz:
                        gz.close()
            elif "b" in mode:
                yield raw
            else:
                f = io.TextIOWrapper(raw, encoding="utf-8", newline="")
                try:
                    yield f
                finally:
                    f.detach()
        finally:
            raw.flush()
            raw.close()
        _written(path, fd, tmp)
    except OSError as exc:
        _discard(fd, tmp)
        if exc.filename is None:  # a write error: say which file
            raise OSError(exc.errno, exc.strerror, str(path)) from exc
        raise
    except BaseException:
        _discard(fd, tmp)
        raise


_TMP_SUFFIX = ".tmp"


def _written(path: Path, fd: int, tmp: str) -> None:
    """Make a finished temporary file ``path``: on the disk, renamed, the rename on the disk."""
    os.fsync(fd)
    os.replace(tmp, path)
    os.close(fd)  # the lock goes with it
    d = os.open(path.parent, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(d)
    finally:
        os.close(d)


def _discard(fd: int, tmp: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)
    with contextlib.suppress(OSError):
        os.close(fd)


def _remove_dead_temporaries(path: Path) -> None:
    """Remove temporary files of ``path`` left by writers that died: a live writer holds
    the lock on its file (:func:`atomic_write`), a dead one's lock is gone with it."""
    import glob

    for tmp in glob.glob(glob.escape(str(path.parent / f".{path.name}.")) + "*" + _TMP_SUFFIX):
        try:
            fd = os.open(tmp, os.O_RDONLY)
        except OSError:
            continue  # gone meanwhile
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue  # its writer is alive
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        os.close(fd)


def open_text(path: Path):
    """A text file for reading, gzip-decompressed for ``.gz`` (UTF-8; a byte-order mark,
    which spreadsheets write, is accepted and dropped)."""
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8-sig")
    return open(path, encoding="utf-8-sig")


def check_output_path(
    out: str | os.PathLike, inputs: Iterable[str | os.PathLike], what: str
) -> None:
    """An output path must be a new or a regular file that is none of ``inputs``: a
    write goes to a temporary name renamed onto it, which would replace a symbolic link,
    a pipe or a device by a plain file (or overwrite an input).  ValueError naming
    ``what`` (the option or argument) and the path."""
    out = Path(out)
    if out.is_symlink():
        raise ValueError(f"{what} {out}: is a symbolic link; give the file itself")
    if out.exists() and not out.is_file():
        raise ValueError(f"{what} {out}: not a regular file (a directory, pipe or device)")
    for i in inputs:
        i = Path(i)
        if not i.exists():
            continue
        if (out.exists() and os.path.samefile(i, out)) or i.resolve() == out.resolve():
            raise ValueError(f"{what} {out}: is the input {i}; give another output")


def check_input_file(path: str | os.PathLike, what: str = "") -> None:
    """An input read whole must be a regular file: ``/dev/zero`` or a pipe would be
    read for ever (ValueError naming it)."""
    p = Path(path)
    if p.exists() and not p.is_file():
        raise ValueError(f"{what}{' ' if what else ''}{p}: not a regular file (a directory, "
                         "pipe or device)")  # fmt: skip
