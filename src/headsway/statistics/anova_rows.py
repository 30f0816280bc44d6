"""The ANOVA's rows of a cohort: the two-way repeated-measures ANOVA, the amplitude
effect within each vision level (and, with more than two amplitudes, every pair of them,
Holm-adjusted together), each Holm-adjusted across the parameters of a variant, on a
cohort's design (:class:`headsway.experiment.design.Design`: a test the design has no
levels for says so)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..experiment.design import PAPER_DESIGN, VISIONS, Design
from ..model.parameters import COMBINATIONS
from ..model.variants import Variant
from .anova import AnovaResult, amplitude_effect, holm, oneway_rm, paired_effect, rm_anova
from .trials import with_combinations

__all__ = ["GAINS", "TESTS", "design_tests"]

#: The tests of the paper's design, in table order.
TESTS = ("vision", "amplitude", "vision:amplitude", "amplitude within EC", "amplitude within EO")

#: Gains, whose ANOVA is also done on their logarithms.
GAINS = ("K_P", "K_D", "K_PP", "K_PD", "K_G", *COMBINATIONS)


def design_tests(design: Design) -> list[str]:
    """The ANOVA's tests of a design: :data:`TESTS`, and with more than two amplitudes the
    amplitude contrast of every pair of them within each vision level (``amplitude 2 - 1
    deg within EC``)."""
    out = list(TESTS)
    amps = design.amplitudes_deg
    if len(amps) > 2:
        out += [
            f"amplitude {hi:g} - {lo:g} deg within {v}"
            for v in design.visions
            for i, lo in enumerate(amps)
            for hi in amps[i + 1 :]
        ]
    return out


def _family(test: str) -> str:
    """The Holm family of a test: its own (across parameters), or, for the pairwise
    amplitude contrasts, all pairs within that vision level."""
    pairwise = test.endswith(tuple(f"deg within {v}" for v in VISIONS))
    return f"pairs within {test.rsplit(' ', 1)[1]}" if pairwise else test


def _tests(data: list[dict], reported: Sequence[str], design: Design) -> dict:
    """Per test of :func:`design_tests` (``two-way``: the three effects of the two-way
    ANOVA) the parameters' results.  A test the design has no levels for is a result whose
    message says so; with one vision level the amplitude effect is the one within it, and
    with one amplitude the vision effect the paired one at it."""
    amps, vis = design.amplitudes_deg, design.visions
    out: dict[str, list[AnovaResult]] = {}
    for test in TESTS:
        why = design.does_not_apply(test)
        if why:
            out[test] = [AnovaResult(k, 0, message=why) for k in reported]

    def within(v: str) -> list[AnovaResult]:
        conds = [(v, a) for a in amps]
        if len(amps) == 2:
            return [amplitude_effect(data, k, v, amps) for k in reported]
        what = f"all {len(amps)} amplitudes"
        return [oneway_rm(data, k, conds, "amplitude", what) for k in reported]

    if len(vis) == 2 and len(amps) >= 2:
        out["two-way"] = [rm_anova(data, k, vis, amps) for k in reported]
    elif len(vis) == 1 and len(amps) >= 2:
        out["amplitude"] = within(vis[0])
    elif len(vis) == 2 and len(amps) == 1:
        out["vision"] = [
            paired_effect(data, k, [(v, amps[0]) for v in vis], "vision", "both visions")
            for k in reported
        ]
    for v in vis:
        test = f"amplitude within {v}"
        if test not in out:
            out[test] = within(v)
        if len(amps) > 2:
            for i, lo in enumerate(amps):
                for hi in amps[i + 1 :]:
                    out[f"amplitude {hi:g} - {lo:g} deg within {v}"] = [
                        paired_effect(data, k, [(v, hi), (v, lo)], "amplitude", "both amplitudes")
                        for k in reported
                    ]
    return out


def _anova_rows(
    variant: Variant,
    rows: list[dict],
    log: bool = False,
    parameters: Sequence[str] | None = None,
    name: str | None = None,
    design: Design = PAPER_DESIGN,
) -> list[dict]:
    reported = list(parameters) if parameters is not None else variant.reported_parameters()[0]
    data = with_combinations(rows) if any(k in COMBINATIONS for k in reported) else rows
    if log:
        # log of the gains; a gain at 0 (a bound) has no log: that trial is left out of it
        reported = [k for k in reported if k in GAINS]
        data = [
            {**r, **{k: math.log(float(r[k])) if float(r[k]) > 0 else math.nan for k in reported}}
            for r in data
        ]
    results = _tests(data, reported, design)
    tests = design_tests(design)

    def effect(test: str) -> tuple[list[AnovaResult], str]:
        two_way = test in ("vision", "amplitude", "vision:amplitude")
        eff = test if two_way else "amplitude"
        return (results[test] if test in results else results["two-way"]), eff

    adjusted: dict[str, list[float]] = {}
    for fam in dict.fromkeys(_family(t) for t in tests):
        members = [t for t in tests if _family(t) == fam]
        ps = []
        for t in members:
            res, eff = effect(t)
            ps += [r.effects[eff].p if eff in r.effects else math.nan for r in res]
        adj = holm(ps)
        for i, t in enumerate(members):
            adjusted[t] = adj[i * len(reported) : (i + 1) * len(reported)]
    out = []
    for test in tests:
        res, eff = effect(test)
        adj = adjusted[test]
        for k, r, pa in zip(reported, res, adj, strict=True):
            e = r.effects.get(eff)
            out.append(
                {
                    "variant": name or variant.name,
                    "parameter": k,
                    "test": test,
                    "n_subjects": r.n_subjects,
                    "F": e.F if e else math.nan,
                    "df_num": e.df_num if e else math.nan,
                    "df_den": e.df_den if e else math.nan,
                    "p": e.p if e else math.nan,
                    "p_holm": pa,
                    "partial_eta2": e.partial_eta2 if e else math.nan,
                    "dropped": " ".join(r.dropped),
                    "message": r.message,
                }
            )
    return out
