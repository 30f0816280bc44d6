"""One function per workflow rule: paths in, outputs written atomically.

The workflow's scripts call these with ``snakemake.input``/``output``/``params``; nothing
here imports Snakemake.  A trial excluded in its sample sheet, or failing a data-quality
check (:class:`~headsway.ingest.QualityError`), gets an *exclusion record* in place of
each of its per-trial outputs (:func:`headsway.io.write_exclusion`), which later stages
pass on, so the rest of the cohort goes on and the exclusion is listed with its reason.
Any other error (an unreadable file, wrong units, a wrong setting) stops the job with a
message naming the file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .io import atomic_write, read_exclusion, write_exclusion

__all__ = [
    "FIT_COLUMNS",
    "FRF_COLUMNS",
    "angles_trial",
    "collect_excluded",
    "collect_fits",
    "fit_trial_file",
    "frf_trial",
    "ingest_trial",
    "read_frf_table",
    "simulate_cohort",
]

FIT_COLUMNS = (
    "subject",
    "vision",
    "amplitude_deg",
    "trial",
    "K_P",
    "K_D",
    "K_PP",
    "K_PD",
    "K_G",
    "delay_s",
    "theta_G_deg",
    "error",
    "n_evals",
    "converged",
)
SEGMENTS = ("legs", "trunk", "head", "head_trunk")
#: Columns of a trial's FRF table (``results/trials/{cohort}/frf/{trial}.tsv``).
FRF_COLUMNS = (
    "segment",
    "freq_hz",
    "re",
    "im",
    "gain",
    "phase_deg",
    "coherence",
    "gain_ci95",
    "phase_ci95_deg",
)


def _excluded_inputs(*paths: str) -> tuple[str, str] | None:
    for p in paths:
        rec = read_exclusion(p)
        if rec is not None:
            return rec
    return None


def simulate_cohort(
    synthetic: Mapping,
    stimulus: Mapping,
    out_sheet: str,
    out_truth: str,
    raw_dir: str,
    threads: int = 1,
) -> None:
    """Generate a synthetic cohort (:func:`headsway.cohort.generate_cohort`) into the
    workflow's layout: ``trials.tsv``, ``truth.tsv`` and ``raw/`` in one directory."""
    from .cohort import CohortSpec, generate_cohort
    from .config import stimulus as build_stimulus

    out = Path(out_sheet).parent
    if (Path(out_truth), Path(raw_dir)) != (out / "truth.tsv", out / "raw"):
        raise ValueError(f"cohort outputs must be {out}/trials.tsv, truth.tsv and raw/")
    generate_cohort(
        CohortSpec.from_mapping(synthetic), out, stimulus=build_stimulus(stimulus), threads=threads
    )


def ingest_trial(
    raw_path: str,
    out_uniform: str,
    out_quality: str,
    *,
    raw_format: Mapping,
    ingest: Mapping,
    meta: Mapping,
    exclude: str = "",
) -> None:
    """Ingest one raw trial (or write its exclusion records)."""
    from .config import ingest_settings
    from .ingest import QualityError, ingest_file
    from .raw import RawFormat

    if exclude:
        reason = f"excluded in the sample sheet: {exclude}"
        write_exclusion(out_uniform, "sheet", reason)
        write_exclusion(out_quality, "sheet", reason)
        return
    try:
        ingest_file(
            raw_path,
            out_uniform,
            out_quality,
            RawFormat.from_mapping(raw_format),
            ingest_settings(ingest),
            extra_meta=dict(meta),
        )
    except QualityError as exc:
        write_exclusion(out_uniform, "ingest", str(exc))
        write_exclusion(out_quality, "ingest", str(exc))


def angles_trial(
    uniform: str, out_angles: str, *, stimulus: Mapping, amplitude_deg: float, meta: Mapping
) -> None:
    """Angles table of one ingested trial (or pass its exclusion on)."""
    from .angles import angles_file
    from .config import stimulus as build_stimulus
    from .ingest import QualityError

    rec = _excluded_inputs(uniform)
    if rec is not None:
        write_exclusion(out_angles, *rec)
        return
    try:
        angles_file(
            uniform,
            out_angles,
            build_stimulus(stimulus),
            float(amplitude_deg),
            extra_meta=dict(meta),
        )
    except QualityError as exc:
        write_exclusion(out_angles, "angles", str(exc))


def frf_trial(angles: str, out_frf: str, *, stimulus: Mapping, frf: Mapping) -> None:
    """FRFs of legs, trunk, head and head-to-trunk with coherence and 95% bounds (TSV)."""
    from .config import stimulus as build_stimulus
    from .frf import FRFPlan
    from .io import read_angles_table

    rec = _excluded_inputs(angles)
    if rec is not None:
        write_exclusion(out_frf, *rec)
        return
    tab = read_angles_table(angles)
    st = build_stimulus(stimulus).with_amplitude(tab.amplitude_deg)
    plan = FRFPlan.onset(
        tab["stimulus_deg"], tab.fs_hz, tab.onset_s(), st, int(frf.get("discard_cycles", 1))
    )
    sig = {
        "legs": tab["legs_deg"],
        "trunk": tab["trunk_deg"],
        "head": tab["head_deg"],
        "head_trunk": tab["head_deg"] - tab["trunk_deg"],
    }
    with atomic_write(out_frf) as f:
        for k, v in tab.meta.items():
            f.write(f"# {k}: {v}\n")
        f.write("\t".join(FRF_COLUMNS) + "\n")
        for seg in SEGMENTS:
            r = plan.frf(sig[seg])
            ph = np.degrees(r.phase_rad)
            for b in range(r.H.size):
                vals = (
                    r.freq_hz[b],
                    r.H[b].real,
                    r.H[b].imag,
                    r.gain[b],
                    ph[b],
                    r.coherence[b],
                    r.gain_bound[b],
                    math.degrees(r.phase_bound_rad[b]),
                )
                f.write(seg + "\t" + "\t".join(repr(float(x)) for x in vals) + "\n")


def read_frf_table(path: str) -> tuple[dict, dict[str, dict[str, np.ndarray]]]:
    """An FRF table: its header keys and segment -> column -> values (``H`` complex)."""
    from .io import parse_header

    lines = Path(path).read_text(encoding="utf-8").splitlines()
    meta, i = parse_header(lines)
    head = lines[i].split("\t")
    if tuple(head) != FRF_COLUMNS:
        raise ValueError(f"{path}: columns {head}, expected {list(FRF_COLUMNS)}")
    segs: dict[str, dict[str, list]] = {}
    for ln in lines[i + 1 :]:
        cells = ln.split("\t")
        d = segs.setdefault(cells[0], {k: [] for k in head[1:]})
        for k, c in zip(head[1:], cells[1:], strict=True):
            d[k].append(float(c))
    out = {}
    for s, d in segs.items():
        arr = {k: np.array(v) for k, v in d.items()}
        arr["H"] = arr["re"] + 1j * arr["im"]
        out[s] = arr
    return meta, out


def fit_trial_file(
    angles: str,
    out_json: str,
    *,
    variant: str,
    variants: Mapping,
    fit: Mapping,
    anthropometrics: Mapping,
    stimulus: Mapping,
    frf: Mapping,
    nested_json: str | None = None,
) -> None:
    """Fit one variant to one trial; a nesting variant is warm-started from the nested
    variant's fit (``nested_json``)."""
    from .analysis import prepare_table
    from .config import anthropometrics as build_anthro
    from .config import fit_settings
    from .config import stimulus as build_stimulus
    from .config import variants as build_variants
    from .fitting import fit_trial
    from .io import read_angles_table

    rec = _excluded_inputs(angles, *([nested_json] if nested_json else []))
    if rec is not None:
        write_exclusion(out_json, *rec)
        return
    vs = build_variants(variants)
    v = vs[variant]
    tab = read_angles_table(angles)
    st = build_stimulus(stimulus)
    trial = prepare_table(
        tab,
        st,
        discard_cycles=int(frf.get("discard_cycles", 1)),
        lowpass_hz=frf.get("lowpass_hz", 10.0),
    )
    settings = fit_settings(fit)
    anthro = build_anthro(anthropometrics)
    obj = trial.objective(v, anthro, settings.td_substeps)
    if v.nests is not None:
        if nested_json is None:
            raise ValueError(f"variant {variant!r} nests {v.nests!r}: its fit is needed")
        with open(nested_json, encoding="utf-8") as f:
            base = json.load(f)
        res = fit_trial(obj, settings, warm_start=base["params"], warm_error=base["error"])
    else:
        res = fit_trial(obj, settings)
    out = res.to_json_dict()
    out["trial"] = {
        k: tab.meta[k] for k in ("cohort", "subject", "vision", "trial") if k in tab.meta
    }
    out["trial"]["amplitude_deg"] = tab.amplitude_deg
    out["freq_hz"] = [float(x) for x in trial.head.freq_hz]
    out["coherence"] = [float(x) for x in trial.head.coherence]
    with atomic_write(out_json) as f:
        json.dump(out, f, indent=1)
        f.write("\n")


def collect_fits(fit_jsons: Sequence[str], out_tsv: str) -> None:
    """One row per fitted trial (inputs' order), excluded trials left out."""
    with atomic_write(out_tsv) as f:
        f.write("\t".join(FIT_COLUMNS) + "\n")
        for p in fit_jsons:
            if read_exclusion(p) is not None:
                continue
            with open(p, encoding="utf-8") as g:
                d = json.load(g)
            row = {
                **d["trial"],
                **d["params"],
                "error": d["error"],
                "n_evals": d["n_evals"],
                "converged": d["converged"],
            }
            f.write("\t".join(_fmt(row[c]) for c in FIT_COLUMNS) + "\n")


def collect_excluded(records: Sequence[Mapping], out_tsv: str) -> None:
    """``results/excluded.tsv``: cohort, trial identity, stage and reason of every
    excluded trial.  ``records`` hold ``cohort, subject, vision, amplitude_deg, trial``
    and ``path`` (the trial's last per-trial output, an exclusion record or not)."""
    cols = ("cohort", "subject", "vision", "amplitude_deg", "trial", "stage", "reason")
    with atomic_write(out_tsv) as f:
        f.write("\t".join(cols) + "\n")
        for r in records:
            rec = read_exclusion(r["path"])
            if rec is None:
                continue
            stage, reason = rec
            vals = [
                r["cohort"],
                r["subject"],
                r["vision"],
                f"{float(r['amplitude_deg']):g}",
                str(r["trial"]),
                stage,
                reason,
            ]
            f.write("\t".join(vals) + "\n")


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)
