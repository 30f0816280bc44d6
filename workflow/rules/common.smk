# Helpers, validation and input functions shared by the rule files.
import importlib.util
import json
import os
import re
import shutil
import sys
from pathlib import Path

import pandas as pd
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

# The jobs import the package as Python finds it (the editable install, PYTHONPATH); the
# code hashes below read this workflow's src/.  Another copy would run code they do not
# track, so refuse it.
REPO = Path(str(workflow.current_basedir)).resolve().parents[1]
SRC = REPO / "src" / "headsway"
SCRIPTS = REPO / "workflow" / "scripts"
_found = importlib.util.find_spec("headsway")
if _found is not None and _found.origin is not None:
    if Path(_found.origin).resolve().parent != SRC:
        raise WorkflowError(
            f"the jobs would import headsway from {Path(_found.origin).parent}, not from "
            f"this workflow's {SRC}: run `pip install -e .` in {REPO} (or "
            f"set PYTHONPATH={SRC.parent})"
        )
sys.path.insert(0, str(SRC.parent))

from headsway.adapters import config as hcfg  # noqa: E402
from headsway.experiment.design import Design  # noqa: E402
from headsway.formats import provenance  # noqa: E402
from headsway.formats.fingerprint import check_unique_recordings  # noqa: E402
from headsway.formats.names import subject_id, trial_id  # noqa: E402
from headsway.formats.sheets import read_sample_sheet  # noqa: E402
from headsway.model import parameters as hmodel  # noqa: E402
from headsway.model import variants as hvariants  # noqa: E402
from headsway.statistics.tables import COHORT_TABLES  # noqa: E402
from headsway.twin.spec import CohortSpec  # noqa: E402


def _coalesce_scheduler_wakeups():
    """Snakemake 9 starts a wake-up timer per scheduling round, and the rounds multiply
    with the finished jobs (rules/coalesce_wakeups.py): keep one pending at a time."""
    spec = importlib.util.spec_from_file_location(
        "headsway_coalesce_wakeups",
        Path(str(workflow.current_basedir)) / "coalesce_wakeups.py",
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    try:
        from snakemake.scheduling.job_scheduler import JobScheduler
    except ImportError:  # another Snakemake: its own scheduling, unchanged
        return
    mod.install(JobScheduler)


_coalesce_scheduler_wakeups()


def _check_configfile_cohorts():
    """Snakemake merges each ``--configfile`` into config.yaml, dictionaries key by key:
    a file's ``cohorts: {}`` removes nothing, and config.yaml's cohorts join the file's.
    Say so, instead of running cohorts the user did not ask for."""
    from snakemake.common.configfile import load_configfile
    from snakemake.logging import logger

    replaced = getattr(workflow.config_settings, "replace_workflow_config", False)
    asked = set()
    for f in workflow.overwrite_configfiles or ():
        user = load_configfile(f) or {}
        if "cohorts" not in user:
            continue
        if not user["cohorts"]:
            raise WorkflowError(
                f"config key cohorts in {f}: an empty mapping cannot remove the cohorts "
                "of the workflow's config.yaml (Snakemake merges config files); give "
                "your cohorts, and to run only those: snakemake --configfile "
                f"{f} --replace-workflow-config"
            )
        asked |= set(user["cohorts"])
    added = sorted(set(config.get("cohorts") or {}) - asked) if asked else []
    if added and not replaced:
        logger.warning(
            f"cohorts {', '.join(added)} come from the workflow's config.yaml (Snakemake "
            "merges --configfile into it); to run only your file's cohorts add "
            "--replace-workflow-config"
        )


def _check_config_files():
    """Each config file read strictly (headsway.adapters.config.load_yaml): a key given twice, or
    a name YAML reads as a boolean, number or date, stops the run naming file, line and
    key (Snakemake's reader keeps the last duplicate and turns 010 into 8 silently);
    then the names of the merged config are text."""
    try:
        for f in workflow.configfiles:
            hcfg.load_yaml(f)
        hcfg.check_names(config)
    except hcfg.ConfigError as exc:
        raise WorkflowError(str(exc))


_check_config_files()
_check_configfile_cohorts()
if not config.get("cohorts"):
    raise WorkflowError(
        "config key cohorts: at least one cohort is needed (none given)"
    )
validate(config, schema="../schemas/config.schema.yaml")

try:
    COHORTS = hcfg.cohorts(config["cohorts"], base=Path.cwd())
    SETTINGS = hcfg.settings(config)
    SETTINGS.check()
except hcfg.ConfigError as exc:
    raise WorkflowError(str(exc))
VARIANTS = SETTINGS.variants
#: The variant the population figure shows: the paper's where it is configured.
REFERENCE_VARIANT = (
    hmodel.REFERENCE_VARIANT
    if hmodel.REFERENCE_VARIANT in VARIANTS
    else next(iter(VARIANTS))
)
config.setdefault("reference_cohort", next(iter(COHORTS)))
if config["reference_cohort"] not in COHORTS:
    raise WorkflowError(
        f"config key reference_cohort: {config['reference_cohort']!r} is not among the "
        f"cohorts {sorted(COHORTS)}"
    )
#: Every settings section as plain data, every key filled in from the package's
#: settings classes: what the rules pass to their jobs (and what reruns them).
PLAIN = {name: SETTINGS.plain(name) for name in (*hcfg.SECTIONS, "variants")}
#: cohort -> how its raw files are read (a synthetic cohort's: the project's own format;
#: a recorded one's: raw_format with its own keys over it), as plain data for its jobs
FORMATS = {name: c.format_of(SETTINGS.raw_format) for name, c in COHORTS.items()}
RAW_FORMATS = {name: hcfg.section("raw_format", f) for name, f in FORMATS.items()}
#: The run's whole configuration as the jobs see it (the report shows and hashes it).
RUN_CONFIG = {
    "cohorts": config["cohorts"],
    "reference_cohort": config["reference_cohort"],
    **PLAIN,
}


def compile_package():
    """Byte-compile the package once before the jobs start.  Every script job is a new
    Python process, and where Python writes no ``.pyc`` files itself (an editable
    install under ``PYTHONDONTWRITEBYTECODE``) each job compiled the modules it imports
    again.  Only stale or missing files are written; a directory that cannot be written
    is left as it is."""
    import compileall

    compileall.compile_dir(str(SRC), quiet=2)


_STAGE_SERVER = []


def start_stage_server(on_node=()):
    """Start the run's stage server (:mod:`headsway.adapters.zygote_server`): the shell rules' jobs fork
    from a process that has imported what their stages import, instead of importing it
    each.  Local runs (``onstart``), and the Snakemake that runs a SLURM group job's
    members on the job's node (``on_node``: the members' rules, which the executor
    ``headsway-slurm`` names in ``HEADSWAY_NODE_SERVER``); never for a job a scheduler
    places.  The shell rules' stages are read from the rules themselves.  ``HEADSWAY_ZYGOTE=off`` in the
    environment keeps every job a process of its own."""
    from headsway.adapters import zygote, zygote_server

    if not on_node and (
        workflow.non_local_exec
        or workflow.touch
        or workflow.remote_exec
        or workflow.subprocess_exec
    ):
        return
    stages = {
        m.group(1)
        for r in workflow.rules
        if r.shellcmd
        and (not on_node or r.name in on_node)
        and (m := re.match(r"\s*headsway stage (\w+)", r.shellcmd))
    }
    if not stages:
        return
    started = zygote_server.start(stages, Path(".snakemake/headsway/stage-server.log"))
    if started is not None:
        name, proc = started
        os.environ[zygote.ENV] = name
        _STAGE_SERVER.append(proc)


def start_node_stage_server():
    """In a SLURM job's Snakemake (hooks off, so no ``onstart``) that runs the job's
    members itself on the job's node: a server for them, which ends with this process.
    """
    rules = os.environ.get("HEADSWAY_NODE_SERVER", "")
    if workflow.remote_exec and rules:
        start_stage_server(on_node=set(rules.split(",")))


def stop_stage_server():
    """Stop the run's stage server (the run is over)."""
    from headsway.adapters import zygote_server

    while _STAGE_SERVER:
        zygote_server.stop(_STAGE_SERVER.pop())


# The shell rules run the `headsway` command of the Python that runs this workflow: its
# folder goes first on the jobs' PATH (with --use-conda, the rule's environment goes
# before it, with its own `headsway`).
_BIN = Path(sys.executable).parent
if (_BIN / "headsway").exists():
    os.environ["PATH"] = f"{_BIN}{os.pathsep}{os.environ.get('PATH', '')}"
elif shutil.which("headsway") is None:
    raise WorkflowError(
        f"the shell rules run the `headsway` command, which is neither next to "
        f"{sys.executable} nor on PATH: run `pip install -e .` in {REPO}"
    )


def stage_args(**kwargs):
    """The JSON argument of ``headsway stage NAME``: the keyword arguments of
    ``headsway.adapters.stages.NAME`` (paths and settings as plain data), keys sorted so that the
    text, a param of the rule, changes only when an argument does."""
    return json.dumps(kwargs, sort_keys=True, separators=(",", ":"), allow_nan=False)


_CODE = {}
# every Snakemake of a run (a cluster job's too) reads the Snakefile: the code closures
# are analysed once per version of the package's code, and kept
_CLOSURES = provenance.ClosureCache(Path(".snakemake/headsway/code-closures.json"), SRC)


def save_code_closures():
    """Keep the code closures analysed while reading the Snakefile (after its rules)."""
    try:
        _CLOSURES.save()
    except OSError:
        pass  # a folder that cannot be written: analysed again next time


def code_of(script):
    """Content hash of the script ``workflow/scripts/{script}.py`` and of every package
    module its job can import (:func:`headsway.formats.provenance.code_closure`).  Snakemake
    does not track what a script imports; as a param, a change of that code reruns the
    rule, and a change elsewhere does not."""
    if script not in _CODE:
        path = SCRIPTS / f"{script}.py"
        mods = _CLOSURES.closure(provenance.script_entries(path))
        _CODE[script] = provenance.code_hash(mods, SRC, extra=[path])
    return _CODE[script]


def stage_code(stage):
    """Content hash of what a ``headsway stage {stage}`` job can import
    (:func:`headsway.formats.provenance.stage_entries`): the shell rules' counterpart of
    :func:`code_of`."""
    key = ("stage", stage)
    if key not in _CODE:
        mods = _CLOSURES.closure(provenance.stage_entries(stage))
        _CODE[key] = provenance.code_hash(mods, SRC)
    return _CODE[key]


def _trials():
    """(cohort, trial id) -> row: cohort, subject, vision, amplitude_deg, trial, path,
    exclude; in sample-sheet order."""
    out = {}
    for name, c in COHORTS.items():
        if c.synthetic is not None:
            spec = CohortSpec.from_mapping(c.synthetic)
            for s in range(spec.n_subjects):
                for vis, amp in spec.conditions():
                    for tr in range(1, spec.trials + 1):
                        sid = subject_id(s)
                        tid = trial_id(sid, vis, amp, tr)
                        out[(name, tid)] = dict(
                            cohort=name,
                            subject=sid,
                            vision=vis,
                            amplitude_deg=amp,
                            trial=tr,
                            exclude="",
                            synthetic=True,
                            path=f"results/cohorts/{name}/raw/{tid}.tsv.gz",
                            where=f"cohorts.{name}.synthetic",
                        )
        else:
            # the package's reader first: its messages name the file and line (an
            # empty sheet, a row with an extra field); then the schema's value checks
            try:
                rows = read_sample_sheet(c.sheet)
            except (ValueError, FileNotFoundError) as exc:
                raise WorkflowError(f"config key cohorts.{name}.trials: {exc}")
            sheet = pd.read_csv(
                c.sheet,
                sep="\t",
                dtype=str,
                keep_default_na=False,
                comment="#",
                encoding="utf-8-sig",
            )
            try:
                validate(sheet, schema="../schemas/samples.schema.yaml")
            except Exception as exc:
                raise WorkflowError(
                    f"config key cohorts.{name}.trials ({c.sheet}): {exc}"
                )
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
                    where=r.where,
                )
    return out


TRIALS = _trials()


def _designs():
    """cohort -> its design's plain form: the vision levels and amplitudes of its sample
    sheet's rows, excluded trials included (a condition all of whose trials are excluded
    is still the design's: Table 2 says it has no fitted trials)."""
    out = {}
    for c in COHORTS:
        conds = [
            (r["vision"], r["amplitude_deg"]) for (k, _), r in TRIALS.items() if k == c
        ]
        out[c] = Design.of_conditions(conds).plain()
    return out


DESIGNS = _designs()


def _data_fingerprints():
    """Path -> content fingerprint of every recorded trial to analyse (not excluded in
    its sheet), hashed once per version of the file and cached in .snakemake/
    (headsway.formats.provenance.data_fingerprints): the ingest jobs rerun by content, not by
    date.  One recording is one trial: two rows with the same data stop the run."""
    rows = [r for r in TRIALS.values() if not r["synthetic"] and not r["exclude"]]
    if not rows:
        return {}
    try:
        fps = provenance.data_fingerprints(
            [r["path"] for r in rows],
            Path(".snakemake") / "headsway" / "data-hashes.tsv",
        )
        check_unique_recordings((r["where"], r["path"], fps[r["path"]]) for r in rows)
    except (ValueError, OSError) as exc:
        raise WorkflowError(str(exc))
    return fps


DATA = _data_fingerprints()


def _data_provenance():
    """cohort -> what the report names as its data: a recorded cohort's sample sheet and
    the content hashes of the sheet and of its trial files (excluded ones aside)."""
    from headsway.formats.fingerprint import fingerprint

    out = {}
    for name, c in COHORTS.items():
        if c.synthetic is not None:
            out[name] = {"synthetic": True}
            continue
        files = [
            (t, DATA[r["path"]].content)
            for (n, t), r in TRIALS.items()
            if n == name and r["path"] in DATA
        ]
        out[name] = {
            "sheet": str(c.sheet),
            "sheet_content": fingerprint(c.sheet).content,
            "files": len(files),
            "content": provenance.data_hash(files),
        }
    return out


DATA_PROVENANCE = _data_provenance()


def _check_first_raw_files():
    """The first (not excluded) raw file of each cohort from a sample sheet against
    ``raw_format``: its columns and its time unit, before any job (a wrong format would
    otherwise fail or exclude every trial, one job at a time)."""
    for name, c in COHORTS.items():
        if c.synthetic is not None:
            continue
        from headsway.data.raw import check_format

        first = next(
            (r for (n, _), r in TRIALS.items() if n == name and not r["exclude"]), None
        )
        if first is None or not Path(first["path"]).exists():
            continue  # Snakemake names a missing input itself
        try:
            check_format(first["path"], FORMATS[name])
        except ValueError as exc:
            key = f"cohorts.{name}.raw_format" if c.raw_format else "raw_format"
            raise WorkflowError(
                f"config key {key}, checked on the first file of cohort {name} "
                f"({c.sheet}): {exc}"
            )


_check_first_raw_files()
SYNTHETIC = [n for n, c in COHORTS.items() if c.synthetic is not None]
#: Each synthetic cohort's generator settings as plain data, every key filled in (a rule's
#: param, as PLAIN's sections are; a job reads it back with CohortSpec.from_mapping)
SYNTHETIC_PLAIN = {
    n: hcfg.section("synthetic", CohortSpec.from_mapping(COHORTS[n].synthetic))
    for n in SYNTHETIC
}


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
    (the raw file is inside its output directory).  A recorded file reruns its trial by
    its content (raw_content), never by its date: it is ancient()."""
    r = trial_row(wildcards)
    if r["synthetic"]:
        return f"results/cohorts/{r['cohort']}/trials.tsv"
    return ancient(r["path"])


def raw_content(wildcards):
    """The content hash of a recorded trial's raw file (a rerun trigger of ingest), or
    "" for a synthetic or excluded trial."""
    fp = DATA.get(trial_row(wildcards)["path"])
    return fp.content if fp is not None else ""


def variant_chain(variant):
    """Settings of a variant and of the variants it nests (all its fit depends on)."""
    return {v: PLAIN["variants"][v] for v in hvariants.nesting_chain(VARIANTS, variant)}


def partner_angles(wildcards):
    """The angles tables of the same subject's trials (same vision and trial number) at
    the other amplitudes: the fit predicts them (the cross-amplitude test)."""
    r = trial_row(wildcards)
    return [
        f"results/trials/{c}/angles/{t}.tsv.gz"
        for (c, t), o in TRIALS.items()
        if c == wildcards.cohort
        and o["subject"] == r["subject"]
        and o["vision"] == r["vision"]
        and o["trial"] == r["trial"]
        and abs(float(o["amplitude_deg"]) - float(r["amplitude_deg"])) > 1e-6
    ]


def partner_words(wildcards):
    """``partner_angles=PATH`` words of a fit's shell command (a param of wildcards only)."""
    import shlex

    return " ".join(
        f"partner_angles={shlex.quote(p)}" for p in partner_angles(wildcards)
    )


def population_angles(wildcards):
    """The angles tables a population job reads: the cohort's, for a variant pooled
    hierarchically (the two-stage reference needs the fits only)."""
    if wildcards.variant not in SETTINGS.population.hierarchical_variants:
        return []
    return [
        f"results/trials/{wildcards.cohort}/angles/{t}.tsv.gz"
        for t in trials_of(wildcards.cohort)
    ]


def path_words(name, paths_of):
    """A param (of wildcards only) of ``NAME=PATH`` words, one per path of
    ``paths_of(wildcards)``: a list of inputs that grows with the cohort, as words of the
    command line rather than inside the JSON argument (one argument has at most 128 kB).
    """
    import shlex

    return lambda w: " ".join(f"{name}={shlex.quote(p)}" for p in paths_of(w))


angles_words = path_words("angles", population_angles)


def fit_inputs(wildcards):
    d = {
        "angles": f"results/trials/{wildcards.cohort}/angles/{wildcards.trial}.tsv.gz",
        "partners": partner_angles(wildcards),
    }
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


def frf_records(cohort):
    """A cohort's trials for the FRF statistics and the export: identity and FRF table,
    sheet order."""
    return [
        dict(
            trial_id=t,
            subject=r["subject"],
            vision=r["vision"],
            amplitude_deg=r["amplitude_deg"],
            trial=r["trial"],
            path=f"results/trials/{c}/frf/{t}.tsv",
        )
        for (c, t), r in TRIALS.items()
        if c == cohort
    ]


def all_fit_tables(wildcards):
    return [f"results/fits/{c}/{v}.tsv" for c in COHORTS for v in VARIANTS]


# ---------------------------------------------------------------- recovery audit
# the cohort's own level (factor 1) is its main fits
NOISE = [f"{f:g}" for f in SETTINGS.recovery.refit_levels]


def recovery_parts(wildcards):
    return [f"results/recovery/{wildcards.cohort}/x{n}.tsv" for n in NOISE]


def recovery_variant_chain():
    """Settings of the refitted variants and of the variants they nest."""
    out = {}
    for v in SETTINGS.recovery.variants:
        out.update(variant_chain(v))
    return out


def statistics_inputs(wildcards):
    c = wildcards.cohort
    d = {
        "fits": [f"results/fits/{c}/{v}.tsv" for v in VARIANTS],
        "cis": [f"results/fits/{c}/{v}.ci.tsv" for v in VARIANTS],
    }
    if c in SYNTHETIC:
        d["truth"] = f"results/cohorts/{c}/truth.tsv"
        d["refits"] = f"results/recovery/{c}/refits.tsv"
    return d


def cohort_fit_tables(wildcards):
    return {v: f"results/fits/{wildcards.cohort}/{v}.tsv" for v in VARIANTS}


def prts_angles(wildcards):
    """The reference cohort's angles tables (Fig. 5: its trials' PRTS alignment)."""
    ref = config["reference_cohort"]
    return [f"results/trials/{ref}/angles/{t}.tsv.gz" for t in trials_of(ref)]


def stem_of(png):
    """A figure's path without ``.png``: the stages write ``stem.png`` and ``stem.svg``."""
    return png[: -len(".png")]


def frfs_of(wildcards):
    return [
        f"results/trials/{wildcards.cohort}/frf/{t}.tsv"
        for t in trials_of(wildcards.cohort)
    ]


def trial_fit_jsons(wildcards):
    return [
        f"results/trials/{wildcards.cohort}/fits/{v}/{t}.json"
        for t in trials_of(wildcards.cohort)
        for v in VARIANTS
    ]


STAT_TABLES = COHORT_TABLES
#: A cohort's FRF statistics tables that the report reads.
FRF_TABLES = ("frf_bands", "frf_differences", "trial_scores")


def figure_files(cohort):
    """The summary figures of a cohort (PNG), as the report embeds them."""
    out = [
        f"results/figures/{cohort}/fig6_head_frf.png",
        f"results/figures/{cohort}/frf_differences.png",
        f"results/figures/{cohort}/paired_errors.png",
    ]
    out += [f"results/figures/{cohort}/parameters_{v}.png" for v in VARIANTS]
    out += [
        f"results/figures/{cohort}/population.png",
        f"results/figures/{cohort}/population_contrasts.png",
    ]
    if cohort in SYNTHETIC:
        out += [f"results/figures/{cohort}/recovery_{v}.png" for v in VARIANTS]
    return out


def report_inputs(wildcards):
    d = {
        "fits": all_fit_tables(wildcards),
        "excluded": "results/excluded.tsv",
        "between": "results/statistics/between_cohorts.tsv",
        "fig5": "results/figures/fig5_prts.png",
        "stats": [
            f"results/statistics/{c}/{t}.tsv" for c in COHORTS for t in STAT_TABLES
        ],
        "figures": [f for c in COHORTS for f in figure_files(c)],
        "trial_figures": [f"results/figures/{c}/trials" for c in COHORTS],
        "frf_tests": "results/statistics/frf_tests.tsv",
        "frf_stats": [
            f"results/statistics/{c}/{t}.tsv" for c in COHORTS for t in FRF_TABLES
        ],
        "population": [
            f"results/population/{c}/{v}{s}.tsv"
            for c in COHORTS
            for v in VARIANTS
            for s in ("", ".contrasts")
        ],
        "population_between": "results/population/between_cohorts.tsv",
    }
    if len(COHORTS) > 1:
        d["frf_between_figure"] = "results/figures/frf_between.png"
    return d
