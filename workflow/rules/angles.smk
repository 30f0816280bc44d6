# Segment angles and the ideal stimulus aligned to the platform (sub-sample onset).


rule angles:
    input:
        "results/trials/{cohort}/ingest/{trial}.tsv.gz",
    output:
        "results/trials/{cohort}/angles/{trial}.tsv.gz",
    log:
        "logs/angles/{cohort}/{trial}.log",
    benchmark:
        "results/benchmarks/angles/{cohort}/{trial}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        amplitude_deg=lambda w: trial_row(w)["amplitude_deg"],
        meta=trial_meta,
        stimulus=PLAIN["stimulus"],
        code=code_of("angles"),
    script:
        "../scripts/angles.py"
