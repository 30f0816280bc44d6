# Model-free FRF statistics: per cohort its bands, paired tests and trial scores; between
# cohorts the unpaired tests and the one table of every test (headsway.statistics.frfstats).


rule frf_statistics:
    input:
        frfs=frfs_of,
        reference=lambda w: [
            f"results/trials/{config['reference_cohort']}/frf/{t}.tsv"
            for t in trials_of(config["reference_cohort"])
        ],
    output:
        **{
            t: f"results/statistics/{{cohort}}/{t}.tsv"
            for t in (
                "frf_bands",
                "frf_differences",
                "frf_cohort_tests",
                "trial_scores",
            )
        },
    log:
        "logs/frf_statistics/{cohort}.log",
    benchmark:
        "results/benchmarks/frf_statistics/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        records=lambda w: frf_records(w.cohort),
        reference_records=lambda w: frf_records(config["reference_cohort"]),
        reference=config["reference_cohort"],
        frf_statistics=PLAIN["frf_statistics"],
        statistics=PLAIN["statistics"],
        design=lambda w: DESIGNS[w.cohort],
        code=code_of("frf_statistics"),
    script:
        "../scripts/frf_statistics.py"


rule frf_between:
    input:
        frfs=all_frfs,
        tests=[f"results/statistics/{c}/frf_cohort_tests.tsv" for c in COHORTS],
    output:
        tests="results/statistics/frf_tests.tsv",
        differences="results/statistics/frf_differences.tsv",
    log:
        "logs/frf_between.log",
    benchmark:
        "results/benchmarks/frf_between/all.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        records={c: frf_records(c) for c in COHORTS},
        reference=config["reference_cohort"],
        frf_statistics=PLAIN["frf_statistics"],
        statistics=PLAIN["statistics"],
        code=code_of("frf_between"),
    script:
        "../scripts/frf_between.py"
