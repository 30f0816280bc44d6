"""Recovery audit: refit a synthetic cohort's trials at other marker-noise levels.

The cohort's own fits show what the design recovers at the cohort's noise.  To show how
identifiability degrades with noise (docs/conventions.md section 3, "Identifiability"), the
same trials (same truth, same body sway, same noise *streams*) are made again with the
marker noise and the unmodelled neck torque scaled by a factor, and run through the same chain in
memory: ingestion (:func:`headsway.data.ingest.ingest`), angles
(:func:`headsway.data.angles.trial_angles`), the data FRF and the fits
(:func:`headsway.model.analysis.fit_variants`).  Factor 0 is the noiseless trial of the
``clean`` twin (:meth:`~headsway.twin.spec.CohortSpec.as_clean`: the model's own
anthropometrics, an ideal platform; no marker or platform noise, no dropouts, no
time-stamp jitter, no neck torque): what the design can recover in principle.

Only the text round trip of the per-trial files is skipped, so the result is what the
workflow would give for such a recording.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..data.angles import trial_angles
from ..data.ingest import IngestSettings, QualityError, ingest
from ..data.raw import RawTrial
from ..experiment.frf import FRFSettings
from ..experiment.stimulus import PRTSStimulus
from ..formats.names import trial_id
from ..model.analysis import fit_variants, prediction_error, prepare_trial
from ..model.fit_settings import FitSettings
from ..model.parameters import PARAM_NAMES, Anthropometrics
from ..model.variants import Variant
from .cohort import synthetic_raw_trial
from .spec import CohortSpec

__all__ = ["refit_subject"]


def refit_subject(
    spec: CohortSpec,
    subject: int,
    noise_factor: float,
    *,
    stimulus: PRTSStimulus,
    variants: Mapping[str, Variant],
    names: Sequence[str],
    settings: FitSettings = FitSettings(),
    anthro: Anthropometrics = Anthropometrics(),
    ingest_settings: IngestSettings = IngestSettings(),
    frf: FRFSettings = FRFSettings(),
    records: bool = False,
    prepared: bool = False,
) -> list[dict]:
    """Fit every trial of one synthetic subject made at ``noise_factor`` x its marker noise.

    Parameters
    ----------
    spec
        The cohort's generator settings.
    subject
        Subject index (0-based; ``S01`` is 0).
    noise_factor
        Marker and neck-torque noise as a multiple of the cohort's (0: the noiseless
        trial of the clean twin).
    variants, names
        The configured variants and those to fit (nested ones are fitted as needed).
    records
        Add each fit's whole record (``record``, as the fit JSON) to its row.
    prepared
        Add the trial ready for fitting (``prepared``,
        :class:`headsway.model.analysis.PreparedTrial`) and its true parameters (``truth``) to its
        rows (the population estimator's harness builds objectives from them).

    Returns
    -------
    list of dict
        One row per trial and variant: ``variant, subject, vision, amplitude_deg, trial``,
        the edge parameters, ``error, n_evals, converged`` and ``cross_amplitude_error``
        (the mean error of the fit's predictions of the subject's trials at the other
        amplitudes in the same vision condition, as the workflow's fit records; NaN
        without one); a trial that fails a quality check gets ``excluded`` with the
        reason instead of parameters.
    """
    if not noise_factor >= 0:
        raise ValueError(f"recovery noise factor must be >= 0, got {noise_factor}")
    noisy = noise_factor > 0
    sp = spec.scaled_noise(noise_factor) if noisy else spec.as_clean()
    rows = []
    ready = {}  # (vision, amplitude) -> prepared trials
    for vis, amp in spec.conditions():
        for tr in range(1, spec.trials + 1):
            rt = synthetic_raw_trial(sp, subject, vis, amp, tr, noise=noisy, stimulus=stimulus)
            ident = {
                "subject": rt.truth["subject"],
                "vision": vis,
                "amplitude_deg": amp,
                "trial": tr,
            }
            src = f"{trial_id(rt.truth['subject'], vis, amp, tr)} (noise x{noise_factor:g})"
            raw = RawTrial(
                rt.t_raw_s, rt.platform_deg, rt.markers_mm, rt.command_deg, dict(rt.meta), src
            )
            try:
                uni, _ = ingest(raw, ingest_settings)
                ang = trial_angles(uni, stimulus, amp)
            except QualityError as exc:
                rows.extend({"variant": n, **ident, "excluded": str(exc)} for n in names)
                continue
            c = ang.columns
            trial = prepare_trial(
                uni.fs_hz,
                amp,
                ang.alignment.onset_s - float(c["time_s"][0]),
                c["stimulus_deg"],
                c["legs_deg"],
                c["trunk_deg"],
                c["head_deg"],
                stimulus,
                frf=frf,
                source=src,
            )
            ready.setdefault((vis, amp), []).append(trial)
            fits = fit_variants(trial, variants, names, settings, anthro)
            for n, res in fits.items():
                row = {
                    "variant": n,
                    **ident,
                    **res.params,
                    "error": res.error,
                    "chi2": res.chi2,
                    "dof": res.dof,
                    "n_evals": res.n_evals,
                    "converged": res.converged,
                    "at_bound": " ".join(res.at_bound),
                }
                if records:
                    row["record"] = res.to_json_dict()
                if prepared:
                    row["prepared"], row["truth"] = trial, dict(rt.truth)
                rows.append(row)
    for row in rows:
        if "excluded" not in row:
            row["cross_amplitude_error"] = _cross_amplitude_error(
                row, ready, variants[row["variant"]], anthro, settings.td_substeps
            )
    return rows


def _cross_amplitude_error(row, prepared, variant: Variant, anthro, td_substeps: int) -> float:
    """The mean error of a fit's predictions of the same subject's trials at the other
    amplitudes of its vision condition (:func:`headsway.model.analysis.prediction_error`, as
    the workflow's fit records); NaN without such a trial or where a prediction is
    unstable."""
    params = {k: row[k] for k in PARAM_NAMES}
    errs = [
        prediction_error(t, variant, params, anthro, td_substeps)
        for (vis, amp), trials in prepared.items()
        if vis == row["vision"] and amp != row["amplitude_deg"]
        for t in trials
    ]
    m = float(np.mean(errs)) if errs else math.nan
    return m if math.isfinite(m) else math.nan
