"""The FRF statistics of cohorts as table rows (:mod:`headsway.statistics.frfstats` applied to the
trials' band FRFs).

* ``frf_bands`` (per cohort) -- per condition and segment, the simultaneous 95%
  confidence band of the mean and prediction band of a new subject, for the PIR
  (``domain = pir``, per time point) and for gain and phase (``domain = frf``, per band);
* ``frf_differences`` (per cohort: paired; between cohorts: unpaired) -- the confidence
  band of each tested comparison's mean PIR difference;
* ``frf_tests`` -- every test: paired sign-flip (vision, amplitude), unpaired
  permutation (each cohort against the reference), PERMANOVA (across a cohort's
  conditions, within subjects; across cohorts), each in the PIR and, for the paired and
  unpaired ones, the FRF domain; Holm's correction across all of them;
* ``trial_scores`` (per cohort) -- each trial's typicality against the reference cohort
  in its condition, by the head and by the body segments apart (:data:`ROLES`,
  :func:`headsway.statistics.frfstats.profile_statistic`).

A subject's trials in one condition are averaged (in the complex domain) before any
statistic: subjects are the units.  A group too small, an excluded trial, a non-finite
FRF or a trial on another frequency grid gives a row with a ``status`` saying so, never
an exception and never a number without one.  Numbers only; no files.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..model.parameters import CONDITIONS
from .frfstats import (
    FRFStatisticsSettings,
    GroupTooSmall,
    confidence_band,
    difference_band_unpaired,
    gain_phase_confidence,
    gain_phase_prediction,
    generator,
    paired_test,
    permanova,
    pir,
    pir_grid,
    prediction_band,
    profile_null,
    profile_statistic,
    typicality_method,
    typicality_p,
    unpaired_test,
)

__all__ = [
    "BAND_COLUMNS",
    "COHORT_TEST_COLUMNS",
    "COLUMNS",
    "DIFFERENCE_COLUMNS",
    "ROLES",
    "SCORE_COLUMNS",
    "TEST_COLUMNS",
    "Trials",
    "assemble",
    "between_frf_tables",
    "cohort_frf_tables",
    "final_tests",
    "role_segments",
]

BAND_COLUMNS: tuple[str, ...] = (
    "vision",
    "amplitude_deg",
    "segment",
    "domain",
    "quantity",
    "kind",
    "freq_hz",
    "t_s",
    "mean",
    "lower",
    "upper",
    "critical",
    "n_subjects",
    "status",
)
DIFFERENCE_COLUMNS: tuple[str, ...] = (
    "comparison",
    "cohort",
    "reference",
    "design",
    "role",
    "segment",
    "t_s",
    "difference",
    "lower",
    "upper",
    "significant",
    "n_subjects",
    "status",
)
COHORT_TEST_COLUMNS: tuple[str, ...] = (
    "comparison",
    "cohort",
    "reference",
    "design",
    "role",
    "domain",
    "segments",
    "n_subjects",
    "statistic",
    "p",
    "n_resamples",
    "exact",
    "seed",
    "significant_bands",
    "status",
)
#: ``results/statistics/frf_tests.tsv``: the cohorts' tests and the between-cohort ones,
#: with Holm's correction across all of them.
TEST_COLUMNS: tuple[str, ...] = (
    *COHORT_TEST_COLUMNS[:10],
    "p_holm",
    "significant",
    *COHORT_TEST_COLUMNS[10:],
)
SCORE_COLUMNS: tuple[str, ...] = (
    "trial",
    "subject",
    "vision",
    "amplitude_deg",
    "role",
    "reference",
    "n_reference",
    "statistic",
    "typicality",
    "method",
    "typical",
    "status",
)

#: Columns of each table, by table name.
COLUMNS: dict[str, tuple[str, ...]] = {
    "frf_bands": BAND_COLUMNS,
    "frf_differences": DIFFERENCE_COLUMNS,
    "frf_cohort_tests": COHORT_TEST_COLUMNS,
    "frf_tests": TEST_COLUMNS,
    "trial_scores": SCORE_COLUMNS,
}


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


def _band_rows(
    ident: Mapping, seg: str, domain: str, quantity: str, kind: str, x, band, status=""
) -> list[dict]:
    key = "freq_hz" if domain == "frf" else "t_s"
    rows = []
    for j, at in enumerate(x):
        r = {
            **ident,
            "segment": seg,
            "domain": domain,
            "quantity": quantity,
            "kind": kind,
            key: float(at),
            "n_subjects": band.n_units if band else "",
            "status": status,
        }
        if band is not None and band.finite:
            r.update(
                mean=band.centre[j],
                lower=band.lower[j],
                upper=band.upper[j],
                critical=float(band.critical[0]),
            )
        elif band is not None:
            r.update(mean=band.centre[j])
        rows.append(r)
    return rows


def _bands(tr: Trials, cohort: str, st: FRFStatisticsSettings, alpha: float) -> list[dict]:
    rows: list[dict] = []
    if tr.freq_hz.size == 0:
        return rows
    _, t = pir_grid(tr.freq_hz)
    deg = 180.0 / math.pi
    nseg = len(tr.segments)
    for vis, amp in CONDITIONS:
        ident = {"vision": vis, "amplitude_deg": amp}
        subs, H = tr.group(vis, amp)
        try:
            X, _ = _pir_vectors(tr, H)
            name = (cohort, _cond_label(vis, amp))
            conf = confidence_band(
                X,
                alpha,
                st.resamples,
                generator(st.seed, *name, "pir"),
                st.min_subjects,
                blocks=nseg,
            )
            pred = prediction_band(X, alpha, st.min_subjects, blocks=nseg)
        except GroupTooSmall as exc:
            for seg in tr.segments:
                for dom, qs, x in (
                    ("pir", ("pir",), t),
                    ("frf", ("gain", "phase_deg"), tr.freq_hz),
                ):
                    for q in qs:
                        for kind in ("confidence", "prediction"):
                            rows += _band_rows(ident, seg, dom, q, kind, x, None, str(exc))
            continue
        no_pred = (
            ""
            if pred.finite
            else f"{len(subs)} subjects: a {1 - alpha:.0%} prediction band needs at least "
            f"{math.ceil(1 / alpha) - 1}"
        )
        for k, seg in enumerate(tr.segments):
            for kind, b in (("confidence", conf), ("prediction", pred)):
                one = b.part(k, nseg)
                rows += _band_rows(
                    ident, seg, "pir", "pir", kind, t, one, no_pred if kind == "prediction" else ""
                )
            Z = H[:, k, :]
            try:
                g, p = gain_phase_confidence(
                    Z, alpha, st.resamples, generator(st.seed, *name, seg, "frf"), st.min_subjects
                )
                gp, pp = gain_phase_prediction(Z, alpha, st.min_subjects)
            except ValueError as exc:
                for q in ("gain", "phase_deg"):
                    for kind in ("confidence", "prediction"):
                        rows += _band_rows(ident, seg, "frf", q, kind, tr.freq_hz, None, str(exc))
                continue
            rows += _band_rows(ident, seg, "frf", "gain", "confidence", tr.freq_hz, g)
            rows += _band_rows(
                ident, seg, "frf", "phase_deg", "confidence", tr.freq_hz, p.scaled(deg)
            )
            rows += _band_rows(ident, seg, "frf", "gain", "prediction", tr.freq_hz, gp, no_pred)
            rows += _band_rows(
                ident, seg, "frf", "phase_deg", "prediction", tr.freq_hz, pp.scaled(deg), no_pred
            )
    return rows


# ------------------------------------------------------------------ tests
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


def _paired_groups(tr: Trials, a: tuple[str, float], b: tuple[str, float]):
    """Subjects measured in both conditions and their differences ``a - b``."""
    sa, Ha = tr.group(*a)
    sb, Hb = tr.group(*b)
    both = sorted(set(sa) & set(sb))
    ia = [sa.index(s) for s in both]
    ib = [sb.index(s) for s in both]
    return both, Ha[ia] - Hb[ib]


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


def _paired(tr: Trials, cohort: str, st: FRFStatisticsSettings, alpha: float):
    """The paired tests (vision at each amplitude, amplitude in each vision) and the
    PERMANOVA across conditions, each per role (:func:`role_segments`), with the paired
    comparisons' difference bands."""
    tests, diffs = [], []
    plans = []
    amps = sorted({a for _, a in CONDITIONS})
    visions = sorted({v for v, _ in CONDITIONS})
    if "vision" in st.comparisons:
        plans += [(f"EO - EC at {a:g} deg", ("EO", a), ("EC", a)) for a in amps]
    if "amplitude" in st.comparisons:
        plans += [
            (f"{amps[1]:g} - {amps[0]:g} deg in {v}", (v, amps[1]), (v, amps[0])) for v in visions
        ]
    roles = role_segments(tr.segments)
    for label, a, b in plans:
        for role, segs in roles.items():
            sub = tr.select(segs)
            base = {
                "comparison": label,
                "cohort": cohort,
                "reference": "",
                "design": "paired",
                "role": role,
            }
            _, D = _paired_groups(sub, a, b)
            Xd = _pir_vectors(sub, D)[0] if D.size else np.zeros((0, 1))
            done: dict = {}
            rows = _test_rows(
                sub,
                base,
                st,
                alpha,
                lambda data, rng: paired_test(data, st.resamples, rng, st.min_subjects),
                Xd,
                _flat(D),
                done,
            )
            tests += rows
            if "pir" not in done:  # too few subjects: the test's reason
                diffs += _difference_rows(sub, base, None, None, rows[0]["status"])
                continue
            try:
                band = confidence_band(
                    Xd,
                    alpha,
                    st.resamples,
                    generator(st.seed, cohort, label, role, "difference"),
                    st.min_subjects,
                    blocks=len(segs),
                )
                diffs += _difference_rows(sub, base, band, done["pir"].significant(alpha), "")
            except GroupTooSmall as exc:
                diffs += _difference_rows(sub, base, None, None, str(exc))
    if "conditions" in st.comparisons:
        tests += [_permanova_within(tr.select(segs), cohort, role, st)
                  for role, segs in roles.items()]  # fmt: skip
    return tests, diffs


def _permanova_within(tr: Trials, cohort: str, role: str, st: FRFStatisticsSettings) -> dict:
    label = "conditions (" + ", ".join(_cond_label(v, a) for v, a in CONDITIONS) + ")"
    base = {
        "comparison": label,
        "cohort": cohort,
        "reference": "",
        "design": "permanova",
        "role": role,
        "domain": "pir",
        "segments": " ".join(tr.segments),
        "seed": st.seed,
    }
    groups = [tr.group(v, a) for v, a in CONDITIONS]
    complete = sorted(set.intersection(*(set(s) for s, _ in groups))) if groups else []
    if len(complete) < st.min_subjects:
        return {
            **base,
            "n_subjects": len(complete),
            "status": f"PERMANOVA: {len(complete)} subject(s) with every condition, at "
            f"least {st.min_subjects} needed",
        }
    H = np.concatenate([Hg[[s.index(x) for x in complete]] for s, Hg in groups])
    X = _pir_vectors(tr, H)[0]
    labels = np.repeat(np.arange(len(groups)), len(complete))
    strata = np.tile(np.arange(len(complete)), len(groups))
    F, p, _, _ = permanova(
        X,
        labels,
        st.resamples,
        generator(st.seed, cohort, label, role, "pir"),
        strata=strata,
        min_units=st.min_subjects,
    )
    return {
        **base,
        "n_subjects": len(complete),
        "statistic": F,
        "p": p,
        "n_resamples": st.resamples + 1,
        "exact": False,
        "significant_bands": "",
        "status": "",
    }


# ------------------------------------------------------------------ trial scores


def _scores(
    tr: Trials,
    ref: Trials,
    ref_name: str,
    own: bool,
    st: FRFStatisticsSettings,
    alpha: float,
) -> list[dict]:
    """Each trial's typicality per role (:data:`ROLES`) against the reference
    cohort's subjects in its condition (:func:`headsway.statistics.frfstats.profile_statistic`; a
    reference trial against the other subjects)."""
    roles = {
        role: [tr.segments.index(g) for g in segs]
        for role, segs in role_segments(tr.segments).items()
    }
    need = max(st.min_subjects, 4)  # a leave-one-out null of at least 3 units each
    rows = []
    for ident, reason in tr.problems:
        rows += [{**ident, "role": role, "reference": ref_name, "status": reason} for role in roles]
    same_grid = tr.freq_hz.shape == ref.freq_hz.shape and np.allclose(tr.freq_hz, ref.freq_hz)
    nulls: dict = {}
    for i, r in enumerate(tr.rows):
        key = (r["vision"], float(r["amplitude_deg"]))
        subs, H = ref.group(*key)
        left = [j for j, x in enumerate(subs) if not (own and x == r["subject"])]
        note = (
            f"against the other {len(left)} subjects of {ref_name}"
            if own and len(left) < len(subs)
            else ""
        )
        for role, idx in roles.items():
            out = {**r, "role": role, "reference": ref_name, "n_reference": len(left)}
            if len(left) < need:
                rows.append({**out, "status": f"reference {ref_name}, {_cond_label(*key)}: "
                             f"{len(left)} subject(s), at least {need} needed"})  # fmt: skip
                continue
            if not same_grid:
                rows.append(
                    {**out, "status": f"frequency grid differs from the reference {ref_name}'s"}
                )
                continue
            R = H[left][:, idx]
            nk = (key, role, tuple(left))
            if nk not in nulls:
                nulls[nk] = profile_null(R, ref.freq_hz)
            s = float(profile_statistic(tr.H[i : i + 1, idx], R, ref.freq_hz)[0])
            # a reference too small for the conformal p to reach alpha gets the log-t tail
            method = typicality_method(len(left), alpha)
            p = typicality_p(s, nulls[nk], method)
            rows.append({**out, "statistic": s, "typicality": p, "method": method,
                         "typical": p > alpha, "status": note})  # fmt: skip
    return rows


# ------------------------------------------------------------------ entry points
def cohort_frf_tables(
    trials: Trials,
    cohort: str,
    reference: Trials,
    reference_name: str,
    settings: FRFStatisticsSettings,
    alpha: float,
) -> dict[str, list[dict]]:
    """A cohort's ``frf_bands``, ``frf_differences`` (paired), ``frf_cohort_tests`` and
    ``trial_scores`` rows (``reference`` is the reference cohort's trials, the cohort's
    own when it is the reference)."""
    tests, diffs = ([], [])
    if trials.freq_hz.size:
        tests, diffs = _paired(trials, cohort, settings, alpha)
    return {
        "frf_bands": _bands(trials, cohort, settings, alpha),
        "frf_differences": diffs,
        "frf_cohort_tests": tests,
        "trial_scores": _scores(
            trials, reference, reference_name, cohort == reference_name, settings, alpha
        ),
    }


def _unpaired(
    tr: Trials,
    ref: Trials,
    condition: tuple[str, float],
    base: Mapping,
    settings: FRFStatisticsSettings,
    alpha: float,
) -> tuple[list[dict], list[dict]]:
    """One between-cohort comparison of one role in one condition: its test rows and its
    difference band's rows."""
    vis, amp = condition
    _, H1 = tr.group(vis, amp)
    _, H2 = ref.group(vis, amp)
    X1 = _pir_vectors(tr, H1)[0] if H1.size else np.zeros((0, 1))
    X2 = _pir_vectors(ref, H2)[0] if H2.size else np.zeros((0, 1))

    def run(data, rng):
        return unpaired_test(*data, settings.resamples, rng, settings.min_subjects)

    done: dict = {}
    rows = _test_rows(tr, base, settings, alpha, run, (X1, X2), (_flat(H1), _flat(H2)), done)
    if "pir" not in done:
        return rows, _difference_rows(tr, base, None, None, rows[0]["status"])
    name, label, role = base["cohort"], base["comparison"], base["role"]
    try:
        band = difference_band_unpaired(
            X1,
            X2,
            alpha,
            settings.resamples,
            generator(settings.seed, name, label, role, "difference"),
            settings.min_subjects,
            blocks=len(tr.segments),
        )
        return rows, _difference_rows(tr, base, band, done["pir"].significant(alpha), "")
    except GroupTooSmall as exc:
        return rows, _difference_rows(tr, base, None, None, str(exc))


def _permanova_between(
    cohorts: Mapping[str, Trials],
    names: Sequence[str],
    condition: tuple[str, float],
    label: str,
    role: str,
    segs: Sequence[str],
    reference: str,
    settings: FRFStatisticsSettings,
) -> dict:
    """The PERMANOVA across all cohorts of one role in one condition."""
    ref = cohorts[reference]
    base = {
        "comparison": label,
        "cohort": "",
        "reference": reference,
        "design": "permanova",
        "role": role,
        "domain": "pir",
        "segments": " ".join(segs),
        "seed": settings.seed,
    }
    if any(cohorts[c].freq_hz.shape != ref.freq_hz.shape for c in names):
        return {**base, "status": "the cohorts' frequency grids differ"}
    lack = [c for c in names if not set(segs) <= set(cohorts[c].segments)]
    if lack:
        return {**base, "status": f"cohort(s) {lack}: lack segment(s) of {reference}"}
    groups = [cohorts[c].select(segs).group(*condition)[1] for c in names]
    small = [c for c, g in zip(names, groups, strict=True) if g.shape[0] < settings.min_subjects]
    if small:
        return {**base, "status": f"cohort(s) {small}: fewer than {settings.min_subjects} subjects"}
    sub = ref.select(segs)
    X = np.vstack([_pir_vectors(sub, g)[0] for g in groups])
    labels = np.concatenate([np.full(g.shape[0], k) for k, g in enumerate(groups)])
    F, p, _, _ = permanova(
        X, labels, settings.resamples, generator(settings.seed, "", label, role, "pir")
    )
    return {
        **base,
        "n_subjects": X.shape[0],
        "statistic": F,
        "p": p,
        "n_resamples": settings.resamples + 1,
        "exact": False,
        "significant_bands": "",
        "status": "",
    }


def between_frf_tables(
    cohorts: Mapping[str, Trials],
    reference: str,
    settings: FRFStatisticsSettings,
    alpha: float,
) -> tuple[list[dict], list[dict]]:
    """Between-cohort tests and difference bands: every cohort against ``reference`` in
    each condition (unpaired), and a PERMANOVA across all cohorts per condition when
    there are three or more.  Returns ``(tests, differences)`` rows."""
    tests: list[dict] = []
    diffs: list[dict] = []
    if "cohorts" not in settings.comparisons or len(cohorts) < 2:
        return tests, diffs
    ref = cohorts[reference]
    roles = role_segments(ref.segments)
    for name, tr in cohorts.items():
        if name == reference:
            continue
        for vis, amp in CONDITIONS:
            label = f"{name} - {reference} in {_cond_label(vis, amp)}"
            for role, segs in roles.items():
                base = {
                    "comparison": label,
                    "cohort": name,
                    "reference": reference,
                    "design": "unpaired",
                    "role": role,
                }
                same = tr.freq_hz.shape == ref.freq_hz.shape and np.allclose(
                    tr.freq_hz, ref.freq_hz
                )
                if not same or not set(segs) <= set(tr.segments):
                    msg = (
                        f"frequency grids of {name} and {reference} differ"
                        if not same
                        else f"{name} lacks segment(s) of {reference}"
                    )
                    tests += [{**base, "domain": d, "status": msg} for d in ("pir", "frf")]
                    continue
                t_rows, d_rows = _unpaired(
                    tr.select(segs), ref.select(segs), (vis, amp), base, settings, alpha
                )
                tests += t_rows
                diffs += d_rows
    if len(cohorts) >= 3:
        names = list(cohorts)
        for vis, amp in CONDITIONS:
            label = f"cohorts ({', '.join(names)}) in {_cond_label(vis, amp)}"
            for role, segs in roles.items():
                tests.append(_permanova_between(cohorts, names, (vis, amp), label, role, segs,
                                                reference, settings))  # fmt: skip
    return tests, diffs


def final_tests(rows: Sequence[Mapping], alpha: float) -> list[dict]:
    """Every test with Holm's correction across all that have a p value, and
    ``significant`` (Holm p at most ``alpha``)."""
    from .core import holm

    p = [float(r["p"]) if str(r.get("p", "")) not in ("", "nan") else math.nan for r in rows]
    ph = holm(p)
    out = []
    for r, x in zip(rows, ph, strict=True):
        ok = math.isfinite(x)
        out.append({**r, "p_holm": x if ok else "", "significant": (x <= alpha) if ok else ""})
    return out
