# FRFs of legs, trunk, head and head-to-trunk with coherence and 95% bounds.


rule frf:
    input:
        "results/trials/{cohort}/angles/{trial}.tsv.gz",
    output:
        "results/trials/{cohort}/frf/{trial}.tsv",
    log:
        "logs/frf/{cohort}/{trial}.log",
    benchmark:
        "results/benchmarks/frf/{cohort}/{trial}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        args=stage_args(
            stimulus=PLAIN["stimulus"],
            frf=PLAIN["frf"],
        ),
        code=stage_code("frf"),
    shell:
        "headsway stage frf {params.args:q} angles_path={input:q} out_frf={output:q} 2> {log}"
