"""Rule report: the self-contained HTML report."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.report import report  # noqa: E402

sm = snakemake  # noqa: F821
i = sm.input
call(
    report,
    sm.output[0],
    config=sm.params.config,
    settings=sm.params.config,
    data=sm.params.data,
    fits=sm.params.fits,
    excluded=i.excluded,
    statistics=sm.params.statistics,
    between=i.between,
    fig5=i.fig5,
    figures=list(i.figures),
    trial_figures=list(i.trial_figures),
    frf_tests=i.frf_tests,
    frf_between_figure=i.get("frf_between_figure"),
    population=sm.params.population,
    population_between=i.population_between,
)
