# Helpers, validation and input functions shared by the rule files.
import hashlib
import re
import sys
from pathlib import Path

import pandas as pd
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

sys.path.insert(0, str(Path(workflow.basedir) / "src"))

import headsway  # noqa: E402
from headsway import config as hcfg  # noqa: E402
from headsway.raw import read_sample_sheet  # noqa: E402

validate(config, schema="../schemas/config.schema.yaml")

try:
    COHORTS = hcfg.cohorts(config["cohorts"], base=Path.cwd())
    VARIANTS = hcfg.variants(config["variants"])
    hcfg.stimulus(config["stimulus"])
    hcfg.ingest_settings(config["ingest"])
    hcfg.fit_settings(config["fit"])
    hcfg.anthropometrics(config["anthropometrics"])
except hcfg.ConfigError as exc:
    raise WorkflowError(str(exc))
config.setdefault("reference_cohort", next(iter(COHORTS)))
if config["reference_cohort"] not in COHORTS:
    raise WorkflowError(
        f"config key reference_cohort: {config['reference_cohort']!r} is not among the "
        f"cohorts {sorted(COHORTS)}"
    )
SRC = Path(headsway.__file__).parent


def code_hash(*modules):
    """Content hash of the package modules that a step uses. Snakemake does not track
    what a script imports, so a change of their code reruns the rule (via params)."""
    h = hashlib.sha256()
    for m in modules:
        h.update((SRC / f"{m}.py").read_bytes())
    return h.hexdigest()[:16]


def _trials():
    """(cohort, trial id) -> row: cohort, subject, vision, amplitude_deg, trial, path,
    exclude; in sample-sheet order."""
    out = {}
    for name, c in COHORTS.items():
        if c.synthetic is not None:
            spec = headsway.cohort.CohortSpec.from_mapping(c.synthetic)
            for s in range(spec.n_subjects):
                for vis, amp in spec.conditions():
                    for tr in range(1, spec.trials + 1):
                        sid = f"S{s + 1:02d}"
                        tid = f"{sid}_{vis}_{amp:g}_{tr}"
                        out[(name, tid)] = dict(
                            cohort=name,
                            subject=sid,
                            vision=vis,
                            amplitude_deg=amp,
                            trial=tr,
                            exclude="",
                            synthetic=True,
                            path=f"results/cohorts/{name}/raw/{tid}.tsv.gz",
                        )
        else:
            sheet = pd.read_csv(
                c.sheet, sep="\t", dtype=str, keep_default_na=False, comment="#"
            )
            try:
                validate(sheet, schema="../schemas/samples.schema.yaml")
            except Exception as exc:
                raise WorkflowError(
                    f"config key cohorts.{name}.trials ({c.sheet}): {exc}"
                )
            try:
                rows = read_sample_sheet(c.sheet)
            except (ValueError, FileNotFoundError) as exc:
                raise WorkflowError(f"config key cohorts.{name}.trials: {exc}")
            for r in rows:
                out[(name, r.trial_id)] = dict(
                    cohort=name,
                    subject=r.subject,
                    vision=r.vision,
                    amplitude_deg=r.amplitude_deg,
                    trial=r.trial,
                    exclude=r.exclude,
                    synthetic=False,
                    path=str(r.path),
                )
    return out


import headsway.cohort  # noqa: E402

TRIALS = _trials()
SYNTHETIC = [n for n, c in COHORTS.items() if c.synthetic is not None]


def _alt(names):
    return "|".join(
        re.escape(str(n)) for n in sorted(set(names), key=len, reverse=True)
    )


def trials_of(cohort):
    return [t for (c, t) in TRIALS if c == cohort]


def trial_row(wildcards):
    return TRIALS[(wildcards.cohort, wildcards.trial)]


def trial_meta(wildcards):
    r = trial_row(wildcards)
    return dict(
        cohort=r["cohort"], subject=r["subject"], vision=r["vision"], trial=r["trial"]
    )


def raw_input(wildcards):
    """The raw file of a trial; for a synthetic cohort, the generator's sample sheet
    (the raw file is inside its output directory)."""
    r = trial_row(wildcards)
    if r["synthetic"]:
        return f"results/cohorts/{r['cohort']}/trials.tsv"
    return r["path"]


def variant_chain(variant):
    """Settings of a variant and of the variants it nests (all its fit depends on)."""
    out, v = {}, variant
    while v is not None:
        out[v] = config["variants"][v]
        v = VARIANTS[v].nests
    return out


def fit_inputs(wildcards):
    d = {"angles": f"results/trials/{wildcards.cohort}/angles/{wildcards.trial}.tsv.gz"}
    nests = VARIANTS[wildcards.variant].nests
    if nests is not None:
        d["nested"] = (
            f"results/trials/{wildcards.cohort}/fits/{nests}/{wildcards.trial}.json"
        )
    return d


def fits_of(wildcards):
    return [
        f"results/trials/{wildcards.cohort}/fits/{wildcards.variant}/{t}.json"
        for t in trials_of(wildcards.cohort)
    ]


def all_frfs(wildcards):
    return [f"results/trials/{c}/frf/{t}.tsv" for (c, t) in TRIALS]


def all_fit_tables(wildcards):
    return [f"results/fits/{c}/{v}.tsv" for c in COHORTS for v in VARIANTS]
