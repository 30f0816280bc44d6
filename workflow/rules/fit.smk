# Per-trial fits of every model variant; a nesting variant waits for the one it nests.


rule fit:
    input:
        unpack(fit_inputs),
    output:
        "results/trials/{cohort}/fits/{variant}/{trial}.json",
    log:
        "logs/fit/{cohort}/{variant}/{trial}.log",
    benchmark:
        "results/benchmarks/fit/{cohort}/{variant}/{trial}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        variant=lambda w: w.variant,
        variants=lambda w: variant_chain(w.variant),
        fit=config["fit"],
        anthropometrics=config["anthropometrics"],
        stimulus=config["stimulus"],
        frf=config["frf"],
        code=code_hash(
            "stimulus",
            "frf",
            "model",
            "simulation",
            "_kernels",
            "fitting",
            "optimize",
            "analysis",
            "io",
            "numerics",
            "stages",
            "config",
        ),
    script:
        "../scripts/fit.py"


rule collect_fits:
    input:
        fits_of,
    output:
        "results/fits/{cohort}/{variant}.tsv",
    log:
        "logs/collect_fits/{cohort}/{variant}.log",
    conda:
        "../../envs/headsway.yaml"
    params:
        code=code_hash("stages", "io"),
    script:
        "../scripts/collect_fits.py"
