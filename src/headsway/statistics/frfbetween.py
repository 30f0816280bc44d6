"""The FRF statistics between cohorts: every condition of each cohort against the
reference cohort's (unpaired tests, PERMANOVA, difference bands), and the one table of
every test, Holm-corrected across all."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..experiment.design import VISIONS
from ..model.parameters import CONDITIONS
from .bands import (
    difference_band_unpaired,
)
from .frfstats import (
    permanova,
    unpaired_test,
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
from .pir import GroupTooSmall, generator
from .settings import FRFStatisticsSettings

__all__ = ["between_frf_tables", "final_tests"]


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
    # the paper's conditions and any other a cohort has (its design), in Table 2 order
    seen = {(str(r["vision"]), float(r["amplitude_deg"])) for t in cohorts.values() for r in t.rows}
    conditions = sorted(set(CONDITIONS) | seen, key=lambda c: (VISIONS.index(c[0]), c[1]))
    for name, tr in cohorts.items():
        if name == reference:
            continue
        for vis, amp in conditions:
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
        for vis, amp in conditions:
            label = f"cohorts ({', '.join(names)}) in {_cond_label(vis, amp)}"
            for role, segs in roles.items():
                tests.append(_permanova_between(cohorts, names, (vis, amp), label, role, segs,
                                                reference, settings))  # fmt: skip
    return tests, diffs


def final_tests(rows: Sequence[Mapping], alpha: float) -> list[dict]:
    """Every test with Holm's correction across all that have a p value, and
    ``significant`` (Holm p at most ``alpha``)."""
    from .anova import holm

    p = [float(r["p"]) if str(r.get("p", "")) not in ("", "nan") else math.nan for r in rows]
    ph = holm(p)
    out = []
    for r, x in zip(rows, ph, strict=True):
        ok = math.isfinite(x)
        out.append({**r, "p_holm": x if ok else "", "significant": (x <= alpha) if ok else ""})
    return out
