"""Rule report: the self-contained HTML report."""

import sys
from pathlib import Path

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821

import yaml  # noqa: E402

from headsway.report import write_report  # noqa: E402

p = snakemake.params  # noqa: F821
i = snakemake.input  # noqa: F821
figures = {}
for f in i.figures:
    path = Path(f)
    figures.setdefault(path.parent.name, {})[path.stem] = f
write_report(
    snakemake.output[0],  # noqa: F821
    config=p.config,
    config_text=yaml.safe_dump(dict(p.config), sort_keys=True),
    fits=p.fits,
    excluded=i.excluded,
    statistics=p.statistics,
    between=i.between,
    fig5=i.fig5,
    figures=figures,
    trial_figures={Path(d).parent.name: d for d in i.trial_figures},
)
