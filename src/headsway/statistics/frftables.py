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
from collections.abc import Mapping

import numpy as np

from ..experiment.design import PAPER_DESIGN, Design
from .bands import (
    confidence_band,
    gain_phase_confidence,
    gain_phase_prediction,
    prediction_band,
)
from .frfstats import (
    paired_test,
    permanova,
    profile_null,
    profile_statistic,
    typicality_method,
    typicality_p,
)
from .frftrials import (
    Trials,
    _cond_label,
    _difference_rows,
    _flat,
    _pir_vectors,
    _test_rows,
    role_segments,
)
from .pir import GroupTooSmall, generator, pir_grid
from .settings import FRFStatisticsSettings

__all__ = [
    "BAND_COLUMNS",
    "COHORT_TEST_COLUMNS",
    "COLUMNS",
    "DIFFERENCE_COLUMNS",
    "SCORE_COLUMNS",
    "TEST_COLUMNS",
    "cohort_frf_tables",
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


def _bands(
    tr: Trials, cohort: str, st: FRFStatisticsSettings, alpha: float, design: Design
) -> list[dict]:
    rows: list[dict] = []
    if tr.freq_hz.size == 0:
        return rows
    _, t = pir_grid(tr.freq_hz)
    deg = 180.0 / math.pi
    nseg = len(tr.segments)
    for vis, amp in design.conditions:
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


def _paired_groups(tr: Trials, a: tuple[str, float], b: tuple[str, float]):
    """Subjects measured in both conditions and their differences ``a - b``."""
    sa, Ha = tr.group(*a)
    sb, Hb = tr.group(*b)
    both = sorted(set(sa) & set(sb))
    ia = [sa.index(s) for s in both]
    ib = [sb.index(s) for s in both]
    return both, Ha[ia] - Hb[ib]


def _paired(tr: Trials, cohort: str, st: FRFStatisticsSettings, alpha: float, design: Design):
    """The paired tests (vision at each amplitude, amplitude in each vision) and the
    PERMANOVA across conditions, each per role (:func:`role_segments`), with the paired
    comparisons' difference bands; a comparison the design has no levels for is a row
    that says so."""
    tests, diffs = [], []
    plans = []
    amps, visions = design.amplitudes_deg, design.visions
    roles = role_segments(tr.segments)
    for factor, name in (("vision", "EO - EC"), ("amplitude", "amplitude")):
        if factor not in st.comparisons:
            continue
        why = design.does_not_apply(factor)
        if why:
            tests += [{"comparison": name, "cohort": cohort, "reference": "", "design": "paired",
                       "role": role, "status": why} for role in roles]  # fmt: skip
        elif factor == "vision":
            plans += [(f"EO - EC at {a:g} deg", ("EO", a), ("EC", a)) for a in amps]
        else:  # every pair of amplitudes within each vision level (the paper's: one pair)
            plans += [
                (f"{hi:g} - {lo:g} deg in {v}", (v, hi), (v, lo))
                for v in visions
                for i, lo in enumerate(amps)
                for hi in amps[i + 1 :]
            ]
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
    if "conditions" in st.comparisons and len(design.conditions) > 1:
        tests += [_permanova_within(tr.select(segs), cohort, role, st, design)
                  for role, segs in roles.items()]  # fmt: skip
    return tests, diffs


def _permanova_within(
    tr: Trials, cohort: str, role: str, st: FRFStatisticsSettings, design: Design
) -> dict:
    label = "conditions (" + ", ".join(_cond_label(v, a) for v, a in design.conditions) + ")"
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
    groups = [tr.group(v, a) for v, a in design.conditions]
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
    design: Design = PAPER_DESIGN,
) -> dict[str, list[dict]]:
    """A cohort's ``frf_bands``, ``frf_differences`` (paired), ``frf_cohort_tests`` and
    ``trial_scores`` rows (``reference`` is the reference cohort's trials, the cohort's
    own when it is the reference; ``design`` the cohort's conditions)."""
    tests, diffs = ([], [])
    if trials.freq_hz.size:
        tests, diffs = _paired(trials, cohort, settings, alpha, design)
    return {
        "frf_bands": _bands(trials, cohort, settings, alpha, design),
        "frf_differences": diffs,
        "frf_cohort_tests": tests,
        "trial_scores": _scores(
            trials, reference, reference_name, cohort == reference_name, settings, alpha
        ),
    }
