"""A raw recording's content fingerprint (the file's bytes, and its data rows apart from
its header) and the check that one recording is one trial."""

from __future__ import annotations

import os
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

__all__ = ["FINGERPRINT_ROWS", "Fingerprint", "check_unique_recordings", "fingerprint"]


#: Rows after a raw file's ``#`` header (the column row included) that identify its
#: recording: two recordings are never alike to the micrometre for 5 s.
FINGERPRINT_ROWS = 500


@dataclass(frozen=True)
class Fingerprint:
    """Content hashes of a raw trial file: ``content`` of its bytes (what reruns its
    trial), ``data`` of its first :data:`FINGERPRINT_ROWS` rows after the ``#`` header
    lines, decompressed, a byte-order mark and CR line ends dropped (two files with the
    same ``data`` hold the same recording: a copy, with or without its header)."""

    content: str
    data: str


def fingerprint(path: str | os.PathLike) -> Fingerprint:
    """The :class:`Fingerprint` of a raw trial file (format v1, gzipped or not; a C3D
    file, or a file that cannot be decompressed, by its bytes alone: its reader names
    the damage).  Reads the file once and decompresses only its first rows."""
    import hashlib

    path = Path(path)
    raw = path.read_bytes()
    content = hashlib.sha256(raw).hexdigest()[:32]
    if path.suffix.lower() == ".c3d":
        return Fingerprint(content, content)
    head = _first_rows(raw) if path.suffix == ".gz" else raw
    if head is None:
        return Fingerprint(content, content)
    pos = _header_end(head)
    pos = len(head) if pos is None else pos
    rows = head[pos:].split(b"\n", FINGERPRINT_ROWS)[:FINGERPRINT_ROWS]
    body = b"\n".join(r[:-1] if r.endswith(b"\r") else r for r in rows)
    if not body.strip():  # no data to compare: the file is its own
        return Fingerprint(content, content)
    return Fingerprint(content, hashlib.sha256(body).hexdigest()[:32])


def _first_rows(gz: bytes, chunk: int = 1 << 16) -> bytes | None:
    """The decompressed start of a gzip stream (every member), up to the header and
    :data:`FINGERPRINT_ROWS` rows after it; None if it is not gzip."""
    out = bytearray()
    data = gz
    while data:
        d = zlib.decompressobj(wbits=31)
        try:
            for k in range(0, len(data), chunk):
                out += d.decompress(data[k : k + chunk])
                if d.eof or _enough_rows(out):
                    break
        except zlib.error:
            return None
        if _enough_rows(out) or not d.eof:
            break
        data = d.unused_data
    return bytes(out)


def _header_end(buf: bytes | bytearray) -> int | None:
    """Offset of the first line after the leading ``#`` lines (a byte-order mark
    skipped), or None while the header goes on past ``buf``."""
    pos = 3 if buf.startswith(b"\xef\xbb\xbf") else 0
    while buf.startswith(b"#", pos):
        nl = buf.find(b"\n", pos)
        if nl < 0:
            return None
        pos = nl + 1
    return pos if pos < len(buf) else None


def _enough_rows(buf: bytearray) -> bool:
    pos = _header_end(buf)
    return pos is not None and buf.count(b"\n", pos) >= FINGERPRINT_ROWS


def check_unique_recordings(rows: Iterable[tuple[str, str, Fingerprint]]) -> None:
    """One recording, one trial: ``rows`` are ``(where, path, fingerprint)`` of the
    trials to analyse (``where`` names the sheet row); two with the same file, or the
    same data after the header, are a ValueError naming both rows."""
    by_data: dict[str, tuple[str, str]] = {}
    for where, p, fp in rows:
        if fp.data in by_data:
            w0, p0 = by_data[fp.data]
            if os.path.realpath(p) == os.path.realpath(p0):
                how = f"the same file as {w0}"
            else:
                how = f"the same recording (the same data after the header) as {w0}"
            raise ValueError(
                f"{where}: trial file {p} is {how} ({p0}); one recording is one trial "
                "(a copy filed as another subject or condition would be counted twice)"
            )
        by_data[fp.data] = (where, p)
