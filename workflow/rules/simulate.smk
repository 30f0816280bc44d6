# Synthetic cohorts: the digital twin writes raw trials, the sample sheet and the truth.


rule simulate_cohort:
    output:
        sheet="results/cohorts/{cohort}/trials.tsv",
        truth="results/cohorts/{cohort}/truth.tsv",
        raw=directory("results/cohorts/{cohort}/raw"),
    log:
        "logs/simulate/{cohort}.log",
    benchmark:
        "results/benchmarks/simulate/{cohort}.tsv"
    wildcard_constraints:
        cohort=_alt(SYNTHETIC) if SYNTHETIC else "$^",
    # first: every per-trial job waits for it
    priority: 100
    conda:
        "../../envs/headsway.yaml"
    threads: 2
    params:
        args=lambda w: stage_args(
            synthetic=SYNTHETIC_PLAIN[w.cohort], stimulus=PLAIN["stimulus"]
        ),
        code=stage_code("simulate_cohort"),
    shell:
        "headsway stage simulate_cohort --threads {threads} {params.args:q} out_sheet={output.sheet:q} out_truth={output.truth:q} out_raw_dir={output.raw:q} 2> {log}"
