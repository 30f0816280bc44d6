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
        args=lambda w: stage_args(
            stimulus=PLAIN["stimulus"],
            amplitude_deg=trial_row(w)["amplitude_deg"],
            meta=trial_meta(w),
        ),
        code=stage_code("angles"),
    shell:
        "headsway stage angles {params.args:q} uniform={input:q} out_angles={output:q} 2> {log}"
