"""The figures of the report (matplotlib, object API, no pyplot state).

Every function takes plain arrays or table rows and returns a
:class:`matplotlib.figure.Figure`; :func:`.style.save` writes it as PNG (for the
report) and SVG (vector), deterministically (no dates, a fixed SVG hash salt) and atomically.
Colours are the Okabe-Ito palette, safe for colour-blind readers; FRF axes are log-frequency.

* :mod:`.frf`: :func:`~.frf.prts_figure` -- the paper's Fig. 5: PRTS spectrum (power only
  at odd harmonics), one trial's raw FRF at every stimulated harmonic and its band
  averages (bands shaded).
  :func:`~.frf.cohort_frf_figure` -- the paper's Fig. 6: mean head FRF per vision condition,
  averaged in the complex domain, 0.5 and 1 deg in two colours, every trial behind.
  :func:`~.frf.trial_fit_figure` -- one trial's data FRF against each variant's fitted FRF.
* :mod:`.parameters`: parameter distributions per condition, per-trial errors per
  variant, true against fitted parameters.
* :mod:`.population`: forest plots of the population values and contrasts.
* :mod:`.style`: the colours, sizes, log axes, legends and :func:`~.style.save`.
"""
