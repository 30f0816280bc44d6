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
        args=lambda w: stage_args(
            variant=w.variant,
            variants=variant_chain(w.variant),
            fit=PLAIN["fit"],
            anthropometrics=PLAIN["anthropometrics"],
            stimulus=PLAIN["stimulus"],
            frf=PLAIN["frf"],
            nested_json=fit_inputs(w).get("nested"),
        ),
        code=stage_code("fit"),
        partners=partner_words,
    shell:
        "headsway stage fit {params.args:q} angles_path={input.angles:q} {params.partners} out_json={output:q} 2> {log}"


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
