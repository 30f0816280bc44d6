# Statistics tables per cohort (Table 2, ANOVA, variant and recovery audits) and the
# between-cohort mixed models.


rule statistics:
    input:
        unpack(statistics_inputs),
    output:
        expand("results/statistics/{{cohort}}/{table}.tsv", table=STAT_TABLES),
    log:
        "logs/statistics/{cohort}.log",
    benchmark:
        "results/benchmarks/statistics/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        fits=cohort_fit_tables,
        intervals=lambda w: {v: f"results/fits/{w.cohort}/{v}.ci.tsv" for v in VARIANTS},
        variants=PLAIN["variants"],
        synthetic=lambda w: SYNTHETIC_PLAIN.get(w.cohort),
        recovery=PLAIN["recovery"],
        statistics=PLAIN["statistics"],
        design=lambda w: DESIGNS[w.cohort],
        code=code_of("statistics"),
    script:
        "../scripts/statistics.py"


rule between_cohorts:
    input:
        all_fit_tables,
    output:
        "results/statistics/between_cohorts.tsv",
    log:
        "logs/between_cohorts.log",
    benchmark:
        "results/benchmarks/between_cohorts/all.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        fits={c: {v: f"results/fits/{c}/{v}.tsv" for v in VARIANTS} for c in COHORTS},
        variants=PLAIN["variants"],
        reference=config["reference_cohort"],
        statistics=PLAIN["statistics"],
        code=code_of("between_cohorts"),
    script:
        "../scripts/between_cohorts.py"
