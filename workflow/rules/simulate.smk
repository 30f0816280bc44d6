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
        synthetic=lambda w: COHORTS[w.cohort].synthetic,
        stimulus=PLAIN["stimulus"],
        code=code_of("simulate_cohort"),
    script:
        "../scripts/simulate_cohort.py"
