"""Rule export: a cohort's results as one MATLAB file."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

from headsway.adapters.plain import call  # noqa: E402
from headsway.adapters.stages.export import export  # noqa: E402

sm = snakemake  # noqa: F821
t = sm.params.tables
call(
    export,
    sm.params.records,
    t["fits"],
    t["intervals"],
    t["population"],
    t["contrasts"],
    sm.output[0],
    cohort=sm.wildcards.cohort,
    synthetic=sm.params.synthetic,
)
