"""Start-up cost of rerunning data by content (prints; not a timed test).

    python benchmarks/bench_datahash.py [--files 1000 10000] [--keep DIR]

For each N: writes N raw trial files of the real size (the realistic twin's gzipped
files, about 0.8 MB; each made distinct by a first row of its own, so that no two are
the same recording) and a sample sheet of them in a temporary folder, then times what the
workflow's start-up does with them (``workflow/rules/common.smk``): reading the sheet,
the content fingerprints of every file (:func:`headsway.formats.provenance.data_fingerprints`)
cold (no cache: every file read, decompressed and hashed on two threads) and warm (the
cache of the run before: a ``stat`` per file), and the one-recording-one-trial check.
Target (#24): the hashing adds at most 2 s on a warm cache with 10,000 files.
"""

from __future__ import annotations

import argparse
import gzip
import shutil
import tempfile
import time
from pathlib import Path

from headsway.data.raw import write_raw_trial
from headsway.formats.fingerprint import check_unique_recordings
from headsway.formats.provenance import data_fingerprints
from headsway.formats.sheets import read_sample_sheet
from headsway.twin.cohort import synthetic_raw_trial
from headsway.twin.spec import CohortSpec


def _templates(d: Path) -> list[tuple[bytes, bytes, bytes]]:
    """Four real trials of the default twin: (header and column row, first data row,
    the rest gzipped as the generator writes it)."""
    spec = CohortSpec(n_subjects=1, seed=2024)
    out = []
    for k, (vis, amp) in enumerate(spec.conditions()):
        rt = synthetic_raw_trial(spec, 0, vis, amp)
        p = d / f"t{k}.tsv.gz"
        write_raw_trial(p, rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.meta, rt.command_deg)
        text = gzip.decompress(p.read_bytes())
        lines = text.splitlines(keepends=True)
        n_head = next(i for i, ln in enumerate(lines) if not ln.startswith(b"#")) + 1
        head, first = b"".join(lines[:n_head]), lines[n_head]
        out.append((head, first, gzip.compress(b"".join(lines[n_head + 1 :]), compresslevel=1)))
    return out


def _cohort(d: Path, n: int, templates: list[tuple[bytes, bytes, bytes]]) -> Path:
    """N distinct recordings: each file's first row has a time of its own (its first
    gzip member), the rest is its template's (a second member)."""
    raw = d / "raw"
    raw.mkdir(parents=True)
    rows = ["subject\tvision\tamplitude_deg\tpath"]
    conds = [("EC", 0.5), ("EC", 1.0), ("EO", 0.5), ("EO", 1.0)]
    for i in range(n):
        s, (vis, amp) = f"P{i // 4:05d}", conds[i % 4]
        name = f"{s}_{vis}_{amp:g}.tsv.gz"
        head, first, rest = templates[i % 4]
        t0, tail = first.split(b"\t", 1)
        own = head + f"{float(t0) + i * 1e-9:.9f}".encode() + b"\t" + tail
        (raw / name).write_bytes(gzip.compress(own, compresslevel=1) + rest)
        rows.append(f"{s}\t{vis}\t{amp:g}\traw/{name}")
    sheet = d / "trials.tsv"
    sheet.write_text("\n".join(rows) + "\n")
    return sheet


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--files", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--keep", help="write the cohorts here instead of a temporary folder")
    a = ap.parse_args()
    base = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="hs-datahash-"))
    base.mkdir(parents=True, exist_ok=True)
    try:
        templates = _templates(base)
        size = sum(len(gzip.compress(h + f)) + len(r) for h, f, r in templates) / 4
        print(f"raw file size {size / 1e6:.2f} MB (gzipped)")
        print(f"{'files':>7} {'sheet s':>8} {'cold s':>8} {'warm s':>8} {'check s':>8}")
        for n in a.files:
            d = base / f"n{n}"
            shutil.rmtree(d, ignore_errors=True)
            sheet = _cohort(d, n, templates)
            cache = d / ".snakemake" / "headsway" / "data-hashes.tsv"
            t0 = time.perf_counter()
            rows = read_sample_sheet(sheet)
            t_sheet = time.perf_counter() - t0
            paths = [str(r.path) for r in rows]
            t0 = time.perf_counter()
            data_fingerprints(paths, cache)
            t_cold = time.perf_counter() - t0
            t0 = time.perf_counter()
            fps = data_fingerprints(paths, cache)
            t_warm = time.perf_counter() - t0
            t0 = time.perf_counter()
            check_unique_recordings((r.where, p, fps[p]) for r, p in zip(rows, paths, strict=True))
            t_check = time.perf_counter() - t0
            print(f"{n:>7} {t_sheet:>8.2f} {t_cold:>8.2f} {t_warm:>8.2f} {t_check:>8.3f}")
            if not a.keep:
                shutil.rmtree(d)
        print("target: warm <= 2 s with 10,000 files (the hashing a warm start adds)")
    finally:
        if not a.keep:
            shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
