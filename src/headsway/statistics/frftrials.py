"""A cohort's FRFs as the FRF statistics see them: the trials of each condition (``Trials``,
one PIR vector per trial and segment), the roles (the head and head-to-trunk; the body's
legs and trunk, the model's inputs), and the row helpers the within- and between-cohort
tables share."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .pir import GroupTooSmall, generator, pir, pir_grid
from .settings import FRFStatisticsSettings

__all__ = ["ROLES", "Trials", "assemble", "role_segments"]


#: The segments of each role, by which every test and score is made apart: the head (the
#: model's output, the controlled segment) and the body segments that drive it (the
#: model's inputs), so that a finding about the head never rests on the body's
#: significance.  A segment of no role is tested in the role ``other``.
ROLES: dict[str, tuple[str, ...]] = {
    "head": ("head", "head_trunk"),
    "body": ("legs", "trunk"),
}


def role_segments(segments: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """The roles (:data:`ROLES`) of ``segments``, each with its segments present, in the
    order of ``segments``; segments of no role as ``other``; roles without a segment
    left out."""
    known = {g for segs in ROLES.values() for g in segs}
    out = {role: tuple(g for g in segments if g in segs) for role, segs in ROLES.items()}
    out["other"] = tuple(g for g in segments if g not in known)
    return {k: v for k, v in out.items() if v}


def _cond_label(vision: str, amp: float) -> str:
    return f"{vision} {amp:g} deg"


@dataclass(frozen=True)
class Trials:
    """A cohort's usable trials' band FRFs and what was left out.

    Attributes
    ----------
    freq_hz
        The common band centres.
    segments
        Segment names, in the order of ``H``'s second axis.
    rows
        Per usable trial: ``trial, subject, vision, amplitude_deg``.
    H
        ``(trials, segments, bands)`` complex.
    problems
        ``(trial record, reason)`` for each trial left out.
    """

    freq_hz: np.ndarray
    segments: tuple[str, ...]
    rows: tuple[Mapping, ...]
    H: np.ndarray
    problems: tuple[tuple[Mapping, str], ...]

    def group(self, vision: str, amp: float) -> tuple[list[str], np.ndarray]:
        """Subjects (sorted) and their mean FRFs ``(subjects, segments, bands)`` in one
        condition."""
        by: dict[str, list[int]] = {}
        for i, r in enumerate(self.rows):
            if r["vision"] == vision and abs(float(r["amplitude_deg"]) - amp) < 1e-9:
                by.setdefault(r["subject"], []).append(i)
        subs = sorted(by)
        if not subs:
            return [], np.zeros((0, len(self.segments), self.freq_hz.size), complex)
        return subs, np.array([self.H[by[s]].mean(axis=0) for s in subs])

    def select(self, segments: Sequence[str]) -> Trials:
        """The same trials with only ``segments`` (in that order)."""
        idx = [self.segments.index(g) for g in segments]
        return Trials(self.freq_hz, tuple(segments), self.rows, self.H[:, idx], self.problems)


def assemble(records: Sequence[Mapping], segments: Sequence[str]) -> Trials:
    """Trials from per-trial records: ``trial, subject, vision, amplitude_deg`` and either
    ``excluded`` (the reason) or ``freq_hz`` and ``H`` (segment -> complex array).  The
    first usable trial's frequencies are the grid; a trial on another grid, with a
    segment missing or with a non-finite value is left out with its reason."""
    grid = None
    rows, H, problems = [], [], []
    for r in records:
        ident = {k: r[k] for k in ("trial", "subject", "vision", "amplitude_deg")}
        if r.get("excluded"):
            problems.append((ident, f"excluded: {r['excluded']}"))
            continue
        missing = [s for s in segments if s not in r["H"]]
        if missing:
            problems.append((ident, f"no FRF of segment(s) {missing}"))
            continue
        f = np.asarray(r["freq_hz"], dtype=float)
        h = np.array([np.asarray(r["H"][s], dtype=complex) for s in segments])
        if grid is None:
            grid, first = f, r["trial"]
        if f.shape != grid.shape or not np.allclose(f, grid, rtol=1e-9, atol=0):
            problems.append((ident, f"frequency grid {f.tolist()} differs from trial {first}'s"))
            continue
        if not np.all(np.isfinite(h)):
            problems.append((ident, "non-finite FRF values"))
            continue
        rows.append(ident)
        H.append(h)
    if grid is None:
        grid = np.zeros(0)
    H_arr = np.array(H) if H else np.zeros((0, len(segments), grid.size), complex)
    return Trials(grid, tuple(segments), tuple(rows), H_arr, tuple(problems))


def _pir_vectors(tr: Trials, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PIR supervectors ``(units, segments * N)`` and the time points."""
    _, t = pir_grid(tr.freq_hz)
    return _flat(pir(H, tr.freq_hz, t)), t


def _fmt_bands(tr: Trials, sig: np.ndarray, t_s: np.ndarray | None) -> str:
    """Where a test is significant: per segment, the frequencies (FRF domain) or the time
    spans (PIR domain)."""
    nseg = len(tr.segments)
    sig = sig.reshape(nseg, -1)
    out = []
    for k, seg in enumerate(tr.segments):
        idx = np.flatnonzero(sig[k])
        if idx.size == 0:
            continue
        if t_s is None:
            out.append(f"{seg} " + " ".join(f"{tr.freq_hz[i]:g}" for i in idx) + " Hz")
        else:
            dt = t_s[1] - t_s[0]
            runs, start = [], idx[0]
            for a, b in zip(idx, [*idx[1:], None], strict=True):
                if b is None or b != a + 1:
                    runs.append(f"{t_s[start]:.2f}-{t_s[a] + dt:.2f}")
                    if b is not None:
                        start = b
            out.append(f"{seg} " + " ".join(runs) + " s")
    return "; ".join(out)


def _flat(H: np.ndarray) -> np.ndarray:
    """``(units, segments, bands)`` as ``(units, segments * bands)``, also for no units."""
    return H.reshape(H.shape[0], int(np.prod(H.shape[1:])))


def _test_rows(
    tr: Trials,
    base: Mapping,
    st: FRFStatisticsSettings,
    alpha: float,
    run,
    pir_data,
    frf_data,
    results: dict | None = None,
) -> list[dict]:
    """The PIR- and FRF-domain rows of one test; ``run(data, rng)`` gives its
    :class:`~headsway.statistics.frfstats.TestResult`, kept per domain in ``results`` (for the
    difference band's significant points, which are the PIR test's)."""
    out = []
    _, t = pir_grid(tr.freq_hz) if tr.freq_hz.size else (None, None)
    for domain, data in (("pir", pir_data), ("frf", frf_data)):
        row = {**base, "domain": domain, "segments": " ".join(tr.segments), "seed": st.seed}
        try:
            rng = generator(st.seed, base["cohort"], base["comparison"], base["role"], domain)
            res = run(data, rng)
        except GroupTooSmall as exc:
            out.append({**row, "status": str(exc)})
            continue
        if results is not None:
            results[domain] = res
        sig = res.significant(alpha)
        out.append(
            {
                **row,
                "n_subjects": res.n_units,
                "statistic": res.statistic,
                "p": res.p,
                "n_resamples": res.n_resamples,
                "exact": res.exact,
                "significant_bands": _fmt_bands(tr, sig, t if domain == "pir" else None),
                "status": "",
            }
        )
    return out


def _difference_rows(tr: Trials, base: Mapping, band, sig: np.ndarray | None, status: str):
    rows = []
    if tr.freq_hz.size == 0:
        return rows
    _, t = pir_grid(tr.freq_hz)
    nseg = len(tr.segments)
    for k, seg in enumerate(tr.segments):
        part = band.part(k, nseg) if band is not None else None
        for j, at in enumerate(t):
            r = {**base, "segment": seg, "t_s": float(at), "status": status}
            if part is not None:
                r.update(
                    difference=part.centre[j],
                    lower=part.lower[j],
                    upper=part.upper[j],
                    significant=bool(sig[k * t.size + j]) if sig is not None else "",
                    n_subjects=part.n_units,
                )
            rows.append(r)
    return rows
