# Raw markers onto a uniform time base, gaps filled; a quality record per trial.


rule ingest:
    input:
        raw_input,
    output:
        trial="results/trials/{cohort}/ingest/{trial}.tsv.gz",
        quality="results/trials/{cohort}/quality/{trial}.json",
    log:
        "logs/ingest/{cohort}/{trial}.log",
    benchmark:
        "results/benchmarks/ingest/{cohort}/{trial}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        raw=lambda w: trial_row(w)["path"],
        exclude=lambda w: trial_row(w)["exclude"],
        meta=trial_meta,
        raw_format=PLAIN["raw_format"],
        settings=PLAIN["ingest"],
        code=code_of("ingest"),
    script:
        "../scripts/ingest.py"
