# Population values per condition: the trials of a cohort pooled (hierarchical, each
# trial's own likelihood) beside the mean of its fits (two-stage), and between cohorts.


rule population:
    input:
        fits="results/fits/{cohort}/{variant}.tsv",
        angles=population_angles,
    output:
        values="results/population/{cohort}/{variant}.tsv",
        contrasts="results/population/{cohort}/{variant}.contrasts.tsv",
        subjects="results/population/{cohort}/{variant}.subjects.tsv",
        model="results/population/{cohort}/{variant}.model.json",
    log:
        "logs/population/{cohort}/{variant}.log",
    benchmark:
        "results/benchmarks/population/{cohort}/{variant}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        args=lambda w: stage_args(
            variant=w.variant,
            variants=variant_chain(w.variant),
            anthropometrics=PLAIN["anthropometrics"],
            stimulus=PLAIN["stimulus"],
            frf=PLAIN["frf"],
            statistics=PLAIN["statistics"],
            population=PLAIN["population"],
        ),
        angles=angles_words,
        code=stage_code("population"),
    shell:
        "headsway stage population {params.args:q} fits_tsv={input.fits:q} {params.angles}"
        " out_values={output.values:q} out_contrasts={output.contrasts:q}"
        " out_subjects={output.subjects:q} out_model={output.model:q} 2> {log}"


rule population_between:
    input:
        [f"results/population/{c}/{v}.model.json" for c in COHORTS for v in VARIANTS],
    output:
        "results/population/between_cohorts.tsv",
    log:
        "logs/population_between.log",
    conda:
        "../../envs/headsway.yaml"
    params:
        args=stage_args(
            models={
                c: {v: f"results/population/{c}/{v}.model.json" for v in VARIANTS}
                for c in COHORTS
            },
            variants=PLAIN["variants"],
            reference=config["reference_cohort"],
            statistics=PLAIN["statistics"],
        ),
        code=stage_code("population_between"),
    shell:
        "headsway stage population_between {params.args:q} out_tsv={output:q} 2> {log}"
