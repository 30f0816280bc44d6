# A cohort's results as one MATLAB file for the lab's own tools (docs/data-dictionary.md).


rule export:
    input:
        frfs=frfs_of,
        fits=lambda w: [f"results/fits/{w.cohort}/{v}.tsv" for v in VARIANTS],
        intervals=lambda w: [f"results/fits/{w.cohort}/{v}.ci.tsv" for v in VARIANTS],
        population=lambda w: [
            f"results/population/{w.cohort}/{v}{s}.tsv"
            for v in VARIANTS
            for s in ("", ".contrasts")
        ],
    output:
        "results/export/{cohort}.mat",
    log:
        "logs/export/{cohort}.log",
    benchmark:
        "results/benchmarks/export/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        records=lambda w: frf_records(w.cohort),
        tables=lambda w: {
            name: {v: f"results/{where}/{w.cohort}/{v}{s}.tsv" for v in VARIANTS}
            for name, where, s in (
                ("fits", "fits", ""),
                ("intervals", "fits", ".ci"),
                ("population", "population", ""),
                ("contrasts", "population", ".contrasts"),
            )
        },
        synthetic=lambda w: w.cohort in SYNTHETIC,
        code=code_of("export"),
    script:
        "../scripts/export.py"
