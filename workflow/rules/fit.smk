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
        settings=PLAIN["fit"],
        anthropometrics=PLAIN["anthropometrics"],
        stimulus=PLAIN["stimulus"],
        frf=PLAIN["frf"],
        code=code_of("fit"),
    script:
        "../scripts/fit.py"


rule collect_fits:
    input:
        fits_of,
    output:
        fits="results/fits/{cohort}/{variant}.tsv",
        ci="results/fits/{cohort}/{variant}.ci.tsv",
    log:
        "logs/collect_fits/{cohort}/{variant}.log",
    conda:
        "../../envs/headsway.yaml"
    params:
        variants=lambda w: variant_chain(w.variant),
        code=code_of("collect_fits"),
    script:
        "../scripts/collect_fits.py"
