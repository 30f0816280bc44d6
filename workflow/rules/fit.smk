# Per-trial fits of every model variant; a nesting variant waits for the one it nests.


rule fit:
    input:
        unpack(fit_inputs),
    output:
        "results/trials/{cohort}/fits/{variant}/{trial}.json",
    params:
        variant=lambda w: w.variant,
        variants=lambda w: variant_chain(w.variant),
        fit=config["fit"],
        anthropometrics=config["anthropometrics"],
        stimulus=config["stimulus"],
        frf=config["frf"],
        code=code_hash(
            "stimulus", "frf", "model", "simulation", "_kernels", "fitting", "optimize",
            "analysis", "io", "numerics", "stages", "config",
        ),
    log:
        "logs/fit/{cohort}/{variant}/{trial}.log",
    benchmark:
        "results/benchmarks/fit/{cohort}/{variant}/{trial}.tsv"
    conda:
        "../../envs/headsway.yaml"
    script:
        "../scripts/fit.py"


rule collect_fits:
    input:
        fits_of,
    output:
        "results/fits/{cohort}/{variant}.tsv",
    params:
        code=code_hash("stages", "io"),
    log:
        "logs/collect_fits/{cohort}/{variant}.log",
    conda:
        "../../envs/headsway.yaml"
    script:
        "../scripts/collect_fits.py"
