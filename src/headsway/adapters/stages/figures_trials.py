"""The workflow rule ``figures_trials``: :func:`figures_trials`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ...figures.frf import trial_fit_figure
from ...figures.style import save
from ...formats.exclusion import read_exclusion
from ...formats.fits import read_fit_json
from ...formats.frf_table import read_frf_table
from ...numerics.parallel import map_processes


def _trial_figure(args) -> None:
    """One trial's figure (a worker of :func:`figures_trials`)."""
    name, jsons, frf_path, stem = args
    H_models, errors, chi2_dof, H_data, f = {}, {}, {}, None, None
    for v, p in jsons.items():
        if read_exclusion(p) is not None:
            return
        d = read_fit_json(p)
        H_models[v] = np.array([complex(a, b) for a, b in d["H_model"]])
        errors[v] = float(d["error"])
        if d.get("chi2") is not None and d.get("dof"):
            chi2_dof[v] = float(d["chi2"]) / float(d["dof"])
        H_data = np.array([complex(a, b) for a, b in d["H_data"]])
        f = np.array(d["freq_hz"])
    ci = sd = None
    if frf_path and read_exclusion(frf_path) is None:
        head = read_frf_table(frf_path)[1]["head"]
        ci, sd = head["gain_ci95"], head["noise_sd"]
    title = f"Trial {name}: data and fitted FRFs"
    # a diagnostic per trial: a bitmap is enough (an SVG of each would cost a third more)
    fig = trial_fit_figure(f, H_data, H_models, errors, title, ci, sd, chi2_dof)
    save(fig, stem, formats=("png",))


def figures_trials(
    trials: Mapping[str, Mapping[str, str]],
    frfs: Mapping[str, str],
    out_dir: str,
    threads: int = 1,
) -> None:
    """Rule ``figures_trials``: one figure per fitted trial (``{out_dir}/{trial}.png``),
    the data FRF against every variant's fit.  ``trials``: trial ->
    variant -> fit JSON."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(t, js, frfs.get(t), str(out / t)) for t, js in trials.items()]
    map_processes(_trial_figure, jobs, threads, chunksize=4)
