# Synthetic cohorts: the digital twin writes raw trials, the sample sheet and the truth.


rule simulate_cohort:
    output:
        sheet="results/cohorts/{cohort}/trials.tsv",
        truth="results/cohorts/{cohort}/truth.tsv",
        raw=directory("results/cohorts/{cohort}/raw"),
    params:
        synthetic=lambda w: COHORTS[w.cohort].synthetic,
        stimulus=config["stimulus"],
        code=code_hash(
            "stimulus", "model", "simulation", "_kernels", "synthetic", "cohort", "raw",
            "io", "numerics", "stages", "config",
        ),
    wildcard_constraints:
        cohort=_alt(SYNTHETIC) if SYNTHETIC else "$^",
    threads: 2
    log:
        "logs/simulate/{cohort}.log",
    benchmark:
        "results/benchmarks/simulate/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    script:
        "../scripts/simulate_cohort.py"
