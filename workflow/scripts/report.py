"""Rule report: the self-contained HTML report."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

import yaml  # noqa: E402

from headsway.report import write_report  # noqa: E402

p = snakemake.params  # noqa: F821
write_report(
    snakemake.output[0],  # noqa: F821
    config=p.config,
    config_text=yaml.safe_dump(dict(p.config), sort_keys=True),
    fits=p.fits,
    excluded=snakemake.input.excluded,  # noqa: F821
    nests=p.nests,
)
