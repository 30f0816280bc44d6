"""Fitting: recovery of known parameters, identifiability, nesting, robustness."""

import math

import numpy as np
import pytest

from headsway.experiment.stimulus import lab_stimulus
from headsway.model.analysis import fit_variants, prepare_trial
from headsway.model.fit_settings import FitSettings
from headsway.model.fitting import fit_trial
from headsway.model.objective import UNSTABLE_COST
from headsway.model.parameters import NeckParams
from headsway.model.variants import BUILTIN_VARIANTS, Variant, builtin_variant, variant_order
from headsway.twin.synthetic import synthetic_trial
from table2 import MEAN, PARAMS, STD, condition

#: Marker-noise-like angle noise (deg): 0.1 mm on markers over the segments' spans
NOISE_DEG = {"legs": 0.007, "trunk": 0.012, "head": 0.05}


def _trial(truth: NeckParams, c: int, seed: int, noise: float = 0.0, theta_fs=0.065, onset=1.7313):
    vis, amp = condition(c)
    st = lab_stimulus(amp)
    tr = synthetic_trial(truth, st, vision=vis, seed=seed, onset_s=onset, theta_fs_deg_s=theta_fs)
    rng = np.random.default_rng(seed + 1000)
    legs = tr.legs_deg + noise * NOISE_DEG["legs"] * rng.standard_normal(tr.legs_deg.size)
    trunk = tr.trunk_deg + noise * NOISE_DEG["trunk"] * rng.standard_normal(tr.legs_deg.size)
    head = tr.head_deg + noise * NOISE_DEG["head"] * rng.standard_normal(tr.legs_deg.size)
    return prepare_trial(tr.fs_hz, amp, tr.onset_s, tr.stimulus_deg, legs, trunk, head, st)


def _recovery_sets():
    out = []
    for c in range(4):
        out.append((c, {k: MEAN[k][c] for k in PARAMS}))
    for c, k, sgn in [
        (0, "K_P", 1),
        (1, "K_G", -1),
        (2, "delay_s", 1),
        (3, "K_PP", 1),
        (0, "K_D", -1),
        (2, "K_PD", 1),
    ]:
        d = {q: MEAN[q][c] for q in PARAMS}
        d[k] = max(d[k] + sgn * STD[k][c], 0.1 * d[k])
        out.append((c, d))
    return out


@pytest.mark.parametrize("c,d", _recovery_sets())
def test_noiseless_variant_ii_recovers_every_parameter_within_1pct(c, d):
    truth = NeckParams(**d)
    trial = _trial(truth, c, seed=7 + c)
    r = fit_variants(trial, BUILTIN_VARIANTS, ["ii"])["ii"]
    assert r.converged
    for k in PARAMS:
        assert r.params[k] == pytest.approx(d[k], rel=0.01), k
    assert r.error < 1e-3


def test_variant_i_flags_its_degeneracy_and_recovers_the_identifiable_combinations():
    """docs/conventions.md section 3, "Identifiability": with theta_FS = 0 only
    K_P (1+K_G), K_D (1+K_G), K_PP, K_PD and the delay are determined."""
    truth = NeckParams(8.48, 1.50, 13.58, 2.38, 0.90, 0.036)
    trial = _trial(truth, 2, seed=3, theta_fs=0.0)
    r = fit_variants(trial, BUILTIN_VARIANTS, ["i"])["i"]
    ident = r.identifiability
    assert set(ident.structural) == {"K_P", "K_D", "K_G"}
    assert set(ident.practical) >= {"K_P", "K_D", "K_G"}
    assert ident.singular_values[-1] < 1e-6 * ident.singular_values[0]
    (combo,) = ident.degenerate_combinations()
    assert set(combo) == {"K_P", "K_D", "K_G"}
    # the null direction moves log K_P and log K_D by -K_G/(1+K_G) per unit of log K_G
    g = r.params["K_G"]
    assert combo["K_P"] / combo["K_G"] == pytest.approx(-g / (1 + g), rel=1e-3)
    assert combo["K_D"] / combo["K_G"] == pytest.approx(-g / (1 + g), rel=1e-3)
    p = r.params
    assert p["K_P"] * (1 + p["K_G"]) == pytest.approx(truth.K_P * (1 + truth.K_G), rel=0.01)
    assert p["K_D"] * (1 + p["K_G"]) == pytest.approx(truth.K_D * (1 + truth.K_G), rel=0.01)
    for k in ("K_PP", "K_PD", "delay_s"):
        assert p[k] == pytest.approx(truth.to_edge()[k], rel=0.01)


def test_variant_ii_on_noiseless_data_is_not_flagged():
    trial = _trial(NeckParams(*[MEAN[k][1] for k in PARAMS]), 1, seed=5)
    ident = fit_variants(trial, BUILTIN_VARIANTS, ["ii"])["ii"].identifiability
    assert ident.structural == () and ident.practical == ()
    assert ident.singular_values[-1] > 1e-4 * ident.singular_values[0]


def test_recovery_with_realistic_marker_noise():
    """How well each parameter is recovered with marker noise of ultrasound systems
    (0.1 mm, NOISE_DEG), 8 trials at the four conditions' Table 2 means.

    Measured (this generator, seeds 100-107): median |relative error|
    K_P 0.16, K_D 0.11, K_PP 0.14, K_PD 0.03, K_G 0.27, delay 0.11, outliers to 100%
    (K_G and the delay): K_PD is well determined, K_G barely.  At a tenth of that noise
    the medians are 0.7-2.8%.  The fits' local standard errors are calibrated: about
    90% of the errors lie within 2 and 94% within 3 of them.
    """
    errs, z = [], []
    for i in range(8):
        c = i % 4
        truth = NeckParams(*[MEAN[k][c] for k in PARAMS])
        trial = _trial(truth, c, seed=100 + i, noise=1.0, onset=1.5 + 0.1 * i + 0.003)
        r = fit_variants(trial, BUILTIN_VARIANTS, ["ii"])["ii"]
        te = truth.to_edge()
        errs.append([r.params[k] / te[k] - 1 for k in PARAMS])
        for k in PARAMS:
            s = r.identifiability.rel_std[k]
            if r.params[k] > 0 and math.isfinite(s):
                z.append(abs(math.log(r.params[k] / te[k])) / s)
    med = dict(zip(PARAMS, np.median(np.abs(errs), axis=0), strict=True))
    bounds = {"K_P": 0.3, "K_D": 0.2, "K_PP": 0.25, "K_PD": 0.06, "K_G": 0.45, "delay_s": 0.2}
    for k, b in bounds.items():
        assert med[k] < b, (k, med[k])
    assert med["K_PD"] < min(med[k] for k in PARAMS if k != "K_PD")  # best determined
    assert np.mean(np.array(z) < 3) > 0.85


def test_nesting_variant_never_fits_worse():
    """iii nests ii and is warm-started from it: on data with a gravity dead zone it
    improves, on noisy data it is never worse."""
    truth = NeckParams(7.16, 1.17, 6.93, 3.78, 0.85, 0.085, math.radians(0.2))
    vis, amp = condition(1)
    st = lab_stimulus(amp)
    tr = synthetic_trial(truth, st, vision=vis, seed=21, onset_s=2.0042)
    trial = prepare_trial(
        tr.fs_hz, amp, tr.onset_s, tr.stimulus_deg, tr.legs_deg, tr.trunk_deg, tr.head_deg, st
    )
    fits = fit_variants(trial, BUILTIN_VARIANTS, ["ii", "iii"], FitSettings(n_starts=2))
    assert fits["iii"].error < 0.5 * fits["ii"].error
    assert fits["iii"].chi2 < 0.5 * fits["ii"].chi2
    assert fits["iii"].params["theta_G_deg"] > 0.05
    noisy = _trial(NeckParams(*[MEAN[k][0] for k in PARAMS]), 0, seed=8, noise=1.0)
    fits = fit_variants(noisy, BUILTIN_VARIANTS, ["ii", "iii"], FitSettings(n_starts=2))
    # never worse in what both minimise, the weighted chi-square
    assert fits["iii"].chi2 <= fits["ii"].chi2


def test_unstable_start_gives_a_large_finite_cost_and_the_fit_goes_on():
    trial = _trial(NeckParams(*[MEAN[k][3] for k in PARAMS]), 3, seed=4)
    v = Variant("low", 0.065, start={"K_P": 0.5, "K_D": 0.1, "K_PP": 1.0, "K_PD": 0.1, "K_G": 0.1})
    obj = trial.objective(v)
    start = v.full({k: v.start_value(k) for k in v.free})
    c = obj.cost(start)
    assert UNSTABLE_COST <= c <= 2 * UNSTABLE_COST
    r = fit_trial(obj, FitSettings(n_starts=3))
    assert math.isfinite(r.error) and r.error < 0.1
    assert np.all(np.isfinite(r.H_model))


def test_fit_is_deterministic():
    trial = _trial(NeckParams(*[MEAN[k][2] for k in PARAMS]), 2, seed=9, noise=1.0)
    a = fit_variants(trial, BUILTIN_VARIANTS, ["ii"], FitSettings(seed=3))["ii"]
    b = fit_variants(trial, BUILTIN_VARIANTS, ["ii"], FitSettings(seed=3))["ii"]
    assert a.params == b.params and a.error == b.error and a.n_evals == b.n_evals


def test_variant_errors_name_the_problem():
    with pytest.raises(ValueError, match="unknown variant"):
        builtin_variant("iv")
    with pytest.raises(ValueError, match="both free and fixed"):
        Variant("x", 0.065, fixed={"K_G": 1.0, "theta_G_deg": 0.0})
    with pytest.raises(ValueError, match="outside its bounds"):
        Variant("x", 0.065, start={"delay_s": 0.5})
    with pytest.raises(ValueError, match="unknown parameter"):
        Variant("x", 0.065, start={"K_Q": 1.0})
    with pytest.raises(ValueError, match="neither free nor fixed"):
        Variant("x", 0.065, fixed={})
    with pytest.raises(ValueError, match="controlled"):
        Variant("x", 0.065, controlled="head")
    with pytest.raises(ValueError, match="nests unknown"):
        variant_order({"a": Variant("a", 0.065, nests="b")})
    with pytest.raises(ValueError, match="theta_fs_deg_s or controlled"):
        variant_order(
            {
                "i": builtin_variant("i"),
                "x": Variant(
                    "x",
                    0.065,
                    free=(*builtin_variant("ii").free, "theta_G_deg"),
                    fixed={},
                    nests="i",
                ),
            }
        )


def _cross_amplitude_errors(spec, n_subjects):
    """Per variant (i, ii): each trial's fit predicting the same subject's other-amplitude
    trial in the same vision condition (the paper's test of the tilt dead zone)."""
    from headsway.data.angles import trial_angles
    from headsway.data.ingest import ingest
    from headsway.data.raw import RawTrial
    from headsway.model.analysis import cross_prediction, prepare_trial
    from headsway.twin.cohort import synthetic_raw_trial

    out = {"i": [], "ii": []}
    for s in range(n_subjects):
        for vis in ("EC", "EO"):
            trials, tabs = {}, {}
            for amp in (0.5, 1.0):
                rt = synthetic_raw_trial(spec, s, vis, amp)
                raw = RawTrial(rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.command_deg,
                               dict(rt.meta), "twin")  # fmt: skip
                uni, _ = ingest(raw)
                a = trial_angles(uni, lab_stimulus(), amp)
                c = a.columns
                onset = a.alignment.onset_s - float(c["time_s"][0])
                trials[amp] = prepare_trial(uni.fs_hz, amp, onset, c["stimulus_deg"],
                                            c["legs_deg"], c["trunk_deg"], c["head_deg"],
                                            lab_stimulus())  # fmt: skip
                tabs[amp] = _AnglesLike(a, amp)
            for amp, other in ((0.5, 1.0), (1.0, 0.5)):
                fits = fit_variants(trials[amp], BUILTIN_VARIANTS, ["i", "ii"], FitSettings())
                for v in ("i", "ii"):
                    out[v].append(
                        cross_prediction(
                            tabs[other],
                            BUILTIN_VARIANTS[v],
                            fits[v].params,
                            stimulus=lab_stimulus(),
                        )
                    )
    return {v: np.array(e) for v, e in out.items()}


class _AnglesLike:
    """An angles table in memory (what :func:`headsway.model.analysis.prepare_table` reads)."""

    def __init__(self, res, amp):
        self.columns, self.meta = res.columns, {**res.meta, "amplitude_deg": amp}
        self.fs_hz, self.amplitude_deg, self.source = 100.0, amp, "twin"
        self._onset = res.meta["onset_s"] - float(res.columns["time_s"][0])

    def __getitem__(self, k):
        return self.columns[k]

    def onset_s(self):
        return self._onset


@pytest.mark.slow
def test_the_dead_zone_predicts_across_amplitudes_when_it_is_real():
    """#20: fit a trial at one amplitude, predict the same subject's trial at the other
    (same vision).  On a twin whose heads have the tilt dead zone (variant ii), ii
    predicts better than the linear i; on a twin made by i, it does not."""
    from dataclasses import replace

    from scipy.stats import wilcoxon

    from headsway.twin.spec import CohortSpec

    # one neck per subject across amplitudes (the paper's premise: the amplitude changes
    # the response through the dead zone, not the neck): no condition effects, nearly all
    # of the parameters' spread a subject's own
    spec = CohortSpec(n_subjects=6, seed=31, effects="none", subject_share=0.99).as_clean()
    dz = _cross_amplitude_errors(spec, 6)
    assert np.mean(dz["ii"]) < np.mean(dz["i"])
    assert wilcoxon(dz["ii"] - dz["i"], alternative="less").pvalue < 0.05
    lin = _cross_amplitude_errors(replace(spec, head_variant="i"), 6)
    assert not np.mean(lin["ii"]) < 0.9 * np.mean(lin["i"])
    assert wilcoxon(lin["ii"] - lin["i"], alternative="less").pvalue > 0.05


def test_the_nesting_chain_is_written_once():
    """``model.variants.nesting_chain``: a variant and those it nests, outermost first
    (the fit stage, the ``headsway fit`` command and the workflow's rule inputs use it);
    an unknown nested variant and a cycle are named."""
    from dataclasses import replace

    from headsway.model.variants import BUILTIN_VARIANTS, nesting_chain

    vs = dict(BUILTIN_VARIANTS)
    assert nesting_chain(vs, "iii") == ["iii", "ii"] and nesting_chain(vs, "ii") == ["ii"]
    vs["iv"] = replace(vs["iii"], name="iv", nests="iii")
    assert nesting_chain(vs, "iv") == ["iv", "iii", "ii"]
    with pytest.raises(ValueError, match="nests unknown variant 'v'"):
        nesting_chain({**vs, "iv": replace(vs["iv"], nests="v")}, "iv")
    with pytest.raises(ValueError, match="cycle: ii -> iii -> ii"):
        nesting_chain({**vs, "ii": replace(vs["ii"], nests="iii")}, "ii")
