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
        args=lambda w: stage_args(
            raw_path=trial_row(w)["path"],
            raw_format=RAW_FORMATS[w.cohort],
            ingest=PLAIN["ingest"],
            meta=trial_meta(w),
            exclude=trial_row(w)["exclude"],
        ),
        code=stage_code("ingest"),
        data=raw_content,
    shell:
        "headsway stage ingest {params.args:q} out_uniform={output.trial:q} out_quality={output.quality:q} 2> {log}"
