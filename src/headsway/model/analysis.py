"""One trial from its angles to fitted model variants.

Glue between the angles table (:mod:`headsway.formats.angles_table`) and the science modules, shared
by the command line and the workflow scripts.  Pure functions of arrays and settings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..experiment.frf import FRFPlan, FRFResult, FRFSettings
from ..experiment.stimulus import PiecewiseLinear, PRTSStimulus
from .fit_settings import FitSettings
from .fitting import FitResult, fit_trial
from .objective import TrialObjective
from .parameters import Anthropometrics
from .simulation import TrialInputs, prepare_inputs
from .variants import Variant, nesting_chain, variant_order

__all__ = [
    "PreparedTrial",
    "cross_prediction",
    "fit_record",
    "fit_variants",
    "prediction_error",
    "prepare_table",
    "prepare_trial",
]


@dataclass(frozen=True)
class PreparedTrial:
    """A trial ready for fitting: the data FRFs, the plan and the model inputs."""

    stimulus: PRTSStimulus
    onset_s: float
    stimulus_fn: PiecewiseLinear
    plan: FRFPlan
    head: FRFResult
    inputs: TrialInputs

    def objective(
        self, variant: Variant, anthro: Anthropometrics = Anthropometrics(), td_substeps: int = 1
    ) -> TrialObjective:
        """The weighted least-squares objective of a variant: the head FRF with the
        record's own noise in each band (:func:`headsway.experiment.noise.band_noise_var`)."""
        return TrialObjective(
            self.inputs,
            self.plan,
            self.head.H,
            variant,
            anthro,
            td_substeps,
            noise_var=self.head.noise_var,
        )


def prepare_trial(
    fs_hz: float,
    amplitude_deg: float,
    onset_s: float,
    stimulus_deg: np.ndarray,
    legs_deg: np.ndarray,
    trunk_deg: np.ndarray,
    head_deg: np.ndarray,
    stimulus: PRTSStimulus,
    *,
    frf: FRFSettings = FRFSettings(),
    source: str = "trial",
    stimulus_tolerance_deg: float = 1e-4,
) -> PreparedTrial:
    """Check a trial's stimulus against the configured PRTS and prepare it for fitting.

    Parameters
    ----------
    fs_hz, amplitude_deg, onset_s
        Sampling rate, the stimulus' nominal peak-to-peak and its onset (s after the
        first sample).
    stimulus_deg, legs_deg, trunk_deg, head_deg
        The angles table's columns.
    stimulus
        The configured PRTS (its amplitude is replaced by ``amplitude_deg``).
    frf
        Discarded cycles and the low-pass of the model inputs.
    source
        Name of the trial for messages.

    Raises
    ------
    ValueError
        If ``stimulus_deg`` is not the configured PRTS at that amplitude and onset.
    """
    st = stimulus.with_amplitude(amplitude_deg)
    fn = st.as_function(onset_s)
    t = np.arange(np.asarray(stimulus_deg).size) / fs_hz
    ideal = fn(t)
    diff = float(np.max(np.abs(ideal - np.asarray(stimulus_deg, dtype=float))))
    if not diff <= stimulus_tolerance_deg * max(1.0, amplitude_deg):
        raise ValueError(
            f"{source}: stimulus_deg differs from the configured PRTS at amplitude "
            f"{amplitude_deg} deg and onset {onset_s:.5f} s by up to {diff:.3g} deg; "
            "check amplitude_deg, onset_s and the stimulus settings"
        )
    plan = FRFPlan.onset(stimulus_deg, fs_hz, onset_s, st, frf.discard_cycles)
    # its noise as the frf stage's: the body's sway regressed out (headsway.experiment.frf)
    head = plan.frf(head_deg, (legs_deg, trunk_deg))
    inputs = prepare_inputs(fs_hz, fn, legs_deg, trunk_deg, frf.lowpass_hz)
    return PreparedTrial(st, onset_s, fn, plan, head, inputs)


def prepare_table(tab, stimulus: PRTSStimulus, frf: FRFSettings = FRFSettings()) -> PreparedTrial:
    """:func:`prepare_trial` for an angles table
    (:class:`headsway.formats.angles_table.AnglesTable`)."""
    return prepare_trial(
        tab.fs_hz,
        tab.amplitude_deg,
        tab.onset_s(),
        tab["stimulus_deg"],
        tab["legs_deg"],
        tab["trunk_deg"],
        tab["head_deg"],
        stimulus,
        frf=frf,
        source=tab.source,
    )


def fit_variants(
    trial: PreparedTrial,
    variants: Mapping[str, Variant],
    names: Sequence[str] | None = None,
    settings: FitSettings = FitSettings(),
    anthro: Anthropometrics = Anthropometrics(),
) -> dict[str, FitResult]:
    """Fit the named variants (default all), fitting nested variants first.

    A variant that nests another is warm-started from that variant's optimum and never
    ends with a larger error; the nested variant is fitted even if not requested.
    """
    wanted = list(variants) if names is None else list(names)
    for n in wanted:
        if n not in variants:
            raise ValueError(f"unknown variant {n!r}; configured: {sorted(variants)}")
    needed = [m for n in wanted for m in nesting_chain(variants, n)]
    out: dict[str, FitResult] = {}
    for n in variant_order({k: variants[k] for k in dict.fromkeys(needed)}):
        v = variants[n]
        obj = trial.objective(v, anthro, settings.td_substeps)
        if v.nests is not None:
            base = out[v.nests]
            out[n] = fit_trial(
                obj, settings, warm_start=base.params, warm_error=math.sqrt(base.chi2)
            )
        else:
            out[n] = fit_trial(obj, settings)
        if not math.isfinite(out[n].error):
            raise ValueError(f"fit of variant {n!r} gave a non-finite error")
    return {n: out[n] for n in wanted}


def fit_record(
    tab,
    variant: str,
    variants: Mapping[str, Variant],
    *,
    stimulus: PRTSStimulus,
    frf: FRFSettings = FRFSettings(),
    settings: FitSettings = FitSettings(),
    anthro: Anthropometrics = Anthropometrics(),
    nested: Mapping | None = None,
    partners: Sequence = (),
) -> dict:
    """Fit one variant to an angles table
    (:class:`headsway.formats.angles_table.AnglesTable`): the record
    that :func:`headsway.formats.fits.write_fit_json` writes.

    A nesting variant is warm-started from ``nested``, the record of the variant it
    nests (:func:`fit_trial` keeps that optimum unless the search beats it).
    ``partners`` are the angles tables of the same subject's trials in the same vision
    condition at the other amplitudes: the fit predicts each (``cross_amplitude``), the
    paper's test of the tilt dead zone (a model whose amplitude dependence is right
    predicts the other amplitude's response from this one's parameters).
    """
    v = variants[variant]
    trial = prepare_table(tab, stimulus, frf)
    obj = trial.objective(v, anthro, settings.td_substeps)
    if v.nests is not None:
        if nested is None:
            raise ValueError(f"variant {variant!r} nests {v.nests!r}: its fit is needed")
        res = fit_trial(
            obj, settings, warm_start=nested["params"], warm_error=math.sqrt(nested["chi2"])
        )
    else:
        res = fit_trial(obj, settings)
    out = res.to_json_dict()
    out["trial"] = {
        k: tab.meta[k] for k in ("cohort", "subject", "vision", "trial") if k in tab.meta
    }
    out["trial"]["amplitude_deg"] = tab.amplitude_deg
    out["freq_hz"] = [float(x) for x in trial.head.freq_hz]
    out["coherence"] = [float(x) for x in trial.head.coherence]
    out["noise_sd"] = [_fin(x) for x in trial.head.noise_sd]
    errs = [
        cross_prediction(p, v, res.params, stimulus=stimulus, frf=frf, anthro=anthro,
                         td_substeps=settings.td_substeps)
        for p in partners
    ]  # fmt: skip
    out["cross_amplitude"] = {
        "trials": [Path(str(p.source)).name for p in partners],
        "errors": [_fin(e) for e in errs],
        "error": _fin(float(np.mean(errs))) if errs else None,
    }
    return out


def cross_prediction(
    tab,
    variant: Variant,
    params: Mapping[str, float],
    *,
    stimulus: PRTSStimulus,
    frf: FRFSettings = FRFSettings(),
    anthro: Anthropometrics = Anthropometrics(),
    td_substeps: int = 1,
) -> float:
    """The paper's error of ``params`` (a fit to another trial) as the prediction of the
    trial ``tab``: its model FRF, driven by this trial's own body sway and stimulus,
    against its head FRF (inf where the parameters are unstable for it)."""
    return prediction_error(prepare_table(tab, stimulus, frf), variant, params, anthro, td_substeps)


def prediction_error(
    trial: PreparedTrial,
    variant: Variant,
    params: Mapping[str, float],
    anthro: Anthropometrics = Anthropometrics(),
    td_substeps: int = 1,
) -> float:
    """:func:`cross_prediction` of a prepared trial."""
    obj = trial.objective(variant, anthro, td_substeps)
    H = obj.model_H(dict(params))
    return obj.error(H) if H is not None else math.inf


def _fin(x: float) -> float | None:
    """A float for strict JSON: None where it is not finite."""
    x = float(x)
    return x if math.isfinite(x) else None
