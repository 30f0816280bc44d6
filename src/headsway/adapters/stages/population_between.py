"""The workflow rule ``population_between``: :func:`population_between`."""

from __future__ import annotations

from collections.abc import Mapping

from ...formats.fits import read_population_model
from ...formats.rows import write_rows
from ...model.variants import Variants
from ...statistics.hierarchical import Hierarchical
from ...statistics.population import BETWEEN_COLUMNS, UNDEFINED_RATIO, between_cohort_rows
from ...statistics.settings import StatisticsSettings
from ...statistics.two_stage import TwoStage


def population_between(
    models: Mapping[str, Mapping[str, str]],
    out_tsv: str,
    *,
    variants: Variants,
    reference: str,
    statistics: StatisticsSettings,
) -> None:
    """Rule ``population_between``: ``results/population/between_cohorts.tsv``, each
    cohort's population values against the reference cohort's, per variant
    (:func:`headsway.statistics.population.between_cohort_rows`)."""
    if len(models) < 2:
        write_rows(out_tsv, BETWEEN_COLUMNS, [], ["one cohort: no between-cohort comparison"])
        return
    alpha = statistics.alpha
    rows = []
    for name in variants:
        loaded = {c: read_population_model(by[name]) for c, by in models.items() if name in by}
        for method, cls, key in (
            ("hierarchical", Hierarchical, "hierarchical"),
            ("two-stage", TwoStage, "two_stage"),
        ):
            # a cohort without fitted trials of the variant (or not pooled) has none
            est = {
                c: cls.from_json_dict(d[key], variants[name])
                for c, d in loaded.items()
                if d[key] is not None
            }
            if reference not in est:
                continue
            rows += [
                {"variant": name, **r}
                for r in between_cohort_rows(est, reference, alpha)
                if r["method"] == method
            ]
    undefined = [UNDEFINED_RATIO] if any(r["ratio"] != r["ratio"] for r in rows) else []
    write_rows(out_tsv, BETWEEN_COLUMNS, rows, undefined)
