# Recovery audit of synthetic cohorts: every trial made again at other marker-noise levels
# and refitted (the cohort's own level is its main fits); one job per level, its subjects
# spread over the job's threads (a job per subject would pay start-up 19 times).


rule recovery_fit:
    output:
        "results/recovery/{cohort}/x{noise}.tsv",
    log:
        "logs/recovery/{cohort}/x{noise}.log",
    benchmark:
        "results/benchmarks/recovery/{cohort}/x{noise}.tsv"
    wildcard_constraints:
        cohort=_alt(SYNTHETIC) if SYNTHETIC else "$^",
        noise=_alt(NOISE) if NOISE else "$^",
    # early, while both cores are free between the cohort's simulation and its per-trial
    # jobs; left to the end, the two-thread jobs wait for both cores and the run's tail
    # grows by their length
    priority: 50
    conda:
        "../../envs/headsway.yaml"
    threads: 2
    params:
        args=lambda w: stage_args(
            synthetic=SYNTHETIC_PLAIN[w.cohort],
            noise_factor=float(w.noise),
            variants=recovery_variant_chain(),
            names=list(SETTINGS.recovery.variants),
            fit=PLAIN["fit"],
            anthropometrics=PLAIN["anthropometrics"],
            stimulus=PLAIN["stimulus"],
            ingest=PLAIN["ingest"],
            frf=PLAIN["frf"],
        ),
        code=stage_code("recovery_fit"),
    shell:
        "headsway stage recovery_fit --threads {threads} {params.args:q} out_tsv={output:q} 2> {log}"


rule collect_recovery:
    input:
        recovery_parts,
    output:
        "results/recovery/{cohort}/refits.tsv",
    log:
        "logs/collect_recovery/{cohort}.log",
    wildcard_constraints:
        cohort=_alt(SYNTHETIC) if SYNTHETIC else "$^",
    conda:
        "../../envs/headsway.yaml"
    params:
        code=code_of("collect_recovery"),
    script:
        "../scripts/collect_recovery.py"
