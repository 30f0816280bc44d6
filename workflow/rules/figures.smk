# Figures (PNG for the report, SVG vector): Fig. 5 and Fig. 6 analogues, parameter
# distributions, paired errors, true against fitted, population values, and one figure
# per trial (PNG).  The summary figures are stage jobs: they fork from the run's stage
# server, which has imported matplotlib and drawn once (the fonts loaded), where a
# script job pays that and Snakemake's preamble (about 2 s each); the per-trial figures
# stay a script, their arguments (every trial's files) too long for a command line.


rule figure_prts:
    input:
        prts_angles,
    output:
        png=report(
            "results/figures/fig5_prts.png",
            caption="../report/fig5.rst",
            category="Figures",
            subcategory="Method",
        ),
        svg="results/figures/fig5_prts.svg",
    log:
        "logs/figures/fig5.log",
    benchmark:
        "results/benchmarks/figure_prts/fig5.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        args=stage_args(stimulus=PLAIN["stimulus"], frf=PLAIN["frf"]),
        angles=path_words("angles_paths", prts_angles),
        stem=lambda w, output: stem_of(output.png),
        code=stage_code("figure_prts"),
    shell:
        "headsway stage figure_prts {params.args:q} {params.angles}"
        " out_stem={params.stem:q} 2> {log}"


rule figure_frf:
    input:
        frfs=frfs_of,
        bands="results/statistics/{cohort}/frf_bands.tsv",
        differences="results/statistics/{cohort}/frf_differences.tsv",
    output:
        png=report(
            "results/figures/{cohort}/fig6_head_frf.png",
            caption="../report/fig6.rst",
            category="Figures",
            subcategory="{cohort}",
        ),
        svg="results/figures/{cohort}/fig6_head_frf.svg",
        diff_png=report(
            "results/figures/{cohort}/frf_differences.png",
            caption="../report/frf_differences.rst",
            category="Figures",
            subcategory="{cohort}",
        ),
        diff_svg="results/figures/{cohort}/frf_differences.svg",
    log:
        "logs/figures/{cohort}/fig6.log",
    benchmark:
        "results/benchmarks/figure_frf/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        args=lambda w: stage_args(cohort=w.cohort),
        frfs=path_words("frfs", frfs_of),
        stem=lambda w, output: stem_of(output.png),
        diff_stem=lambda w, output: stem_of(output.diff_png),
        code=stage_code("figure_frf"),
    shell:
        "headsway stage figure_frf {params.args:q} {params.frfs} bands={input.bands:q}"
        " differences={input.differences:q} out_stem={params.stem:q}"
        " out_differences={params.diff_stem:q} 2> {log}"


rule figure_frf_between:
    input:
        "results/statistics/frf_differences.tsv",
    output:
        png=report(
            "results/figures/frf_between.png",
            caption="../report/frf_differences.rst",
            category="Figures",
            subcategory="Between cohorts",
        ),
        svg="results/figures/frf_between.svg",
    log:
        "logs/figures/frf_between.log",
    benchmark:
        "results/benchmarks/figure_frf_between/all.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        stem=lambda w, output: stem_of(output.png),
        code=stage_code("figure_frf_between"),
    shell:
        "headsway stage figure_frf_between {{}} differences={input:q}"
        " out_stem={params.stem:q} 2> {log}"


# One job per cohort draws every variant's figure (a job's start costs about what a figure
# does).
rule figure_parameters:
    input:
        unpack(cohort_fit_tables),
    output:
        **{
            f"png_{v}": report(
                f"results/figures/{{cohort}}/parameters_{v}.png",
                caption="../report/parameters.rst",
                category="Figures",
                subcategory="{cohort}",
            )
            for v in VARIANTS
        },
        **{
            f"svg_{v}": f"results/figures/{{cohort}}/parameters_{v}.svg"
            for v in VARIANTS
        },
    log:
        "logs/figures/{cohort}/parameters.log",
    benchmark:
        "results/benchmarks/figure_parameters/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        args=lambda w, output: stage_args(
            cohort=w.cohort,
            fits=cohort_fit_tables(w),
            out_stems={v: stem_of(output[f"png_{v}"]) for v in VARIANTS},
            variants=PLAIN["variants"],
            include_unconverged=PLAIN["statistics"]["include_unconverged"],
        ),
        code=stage_code("figure_parameters"),
    shell:
        "headsway stage figure_parameters {params.args:q} 2> {log}"


rule figure_errors:
    input:
        unpack(cohort_fit_tables),
    output:
        png=report(
            "results/figures/{cohort}/paired_errors.png",
            caption="../report/errors.rst",
            category="Figures",
            subcategory="{cohort}",
        ),
        svg="results/figures/{cohort}/paired_errors.svg",
    log:
        "logs/figures/{cohort}/paired_errors.log",
    benchmark:
        "results/benchmarks/figure_errors/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        args=lambda w: stage_args(cohort=w.cohort, fits=cohort_fit_tables(w)),
        stem=lambda w, output: stem_of(output.png),
        code=stage_code("figure_errors"),
    shell:
        "headsway stage figure_errors {params.args:q} out_stem={params.stem:q} 2> {log}"


rule figure_population:
    input:
        values=f"results/population/{{cohort}}/{REFERENCE_VARIANT}.tsv",
        contrasts=f"results/population/{{cohort}}/{REFERENCE_VARIANT}.contrasts.tsv",
    output:
        png=report(
            "results/figures/{cohort}/population.png",
            caption="../report/population.rst",
            category="Figures",
            subcategory="{cohort}",
        ),
        svg="results/figures/{cohort}/population.svg",
        contrasts_png=report(
            "results/figures/{cohort}/population_contrasts.png",
            caption="../report/population.rst",
            category="Figures",
            subcategory="{cohort}",
        ),
        contrasts_svg="results/figures/{cohort}/population_contrasts.svg",
    log:
        "logs/figures/{cohort}/population.log",
    benchmark:
        "results/benchmarks/figure_population/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        args=lambda w: stage_args(
            cohort=w.cohort, variant=REFERENCE_VARIANT, alpha=SETTINGS.statistics.alpha
        ),
        stem=lambda w, output: stem_of(output.png),
        contrasts_stem=lambda w, output: stem_of(output.contrasts_png),
        code=stage_code("figure_population"),
    shell:
        "headsway stage figure_population {params.args:q} values={input.values:q}"
        " contrasts={input.contrasts:q} out_stem={params.stem:q}"
        " out_contrasts_stem={params.contrasts_stem:q} 2> {log}"


rule figure_recovery:
    input:
        unpack(cohort_fit_tables),
        truth="results/cohorts/{cohort}/truth.tsv",
        refits="results/recovery/{cohort}/refits.tsv",
    output:
        **{
            f"png_{v}": report(
                f"results/figures/{{cohort}}/recovery_{v}.png",
                caption="../report/recovery.rst",
                category="Figures",
                subcategory="{cohort}",
            )
            for v in VARIANTS
        },
        **{f"svg_{v}": f"results/figures/{{cohort}}/recovery_{v}.svg" for v in VARIANTS},
    log:
        "logs/figures/{cohort}/recovery.log",
    benchmark:
        "results/benchmarks/figure_recovery/{cohort}.tsv"
    wildcard_constraints:
        cohort=_alt(SYNTHETIC) if SYNTHETIC else "$^",
    conda:
        "../../envs/headsway.yaml"
    params:
        args=lambda w, output: stage_args(
            cohort=w.cohort,
            fits=cohort_fit_tables(w),
            out_stems={v: stem_of(output[f"png_{v}"]) for v in VARIANTS},
            variants=PLAIN["variants"],
        ),
        code=stage_code("figure_recovery"),
    shell:
        "headsway stage figure_recovery {params.args:q} truth={input.truth:q}"
        " refits={input.refits:q} 2> {log}"


rule figures_trials:
    input:
        fits=trial_fit_jsons,
        frfs=frfs_of,
    output:
        directory("results/figures/{cohort}/trials"),
    log:
        "logs/figures/{cohort}/trials.log",
    benchmark:
        "results/benchmarks/figures_trials/{cohort}.tsv"
    conda:
        "../../envs/headsway.yaml"
    threads: 2
    params:
        trials=lambda w: {
            t: {v: f"results/trials/{w.cohort}/fits/{v}/{t}.json" for v in VARIANTS}
            for t in trials_of(w.cohort)
        },
        frfs=lambda w: {
            t: f"results/trials/{w.cohort}/frf/{t}.tsv" for t in trials_of(w.cohort)
        },
        code=code_of("figures_trials"),
    script:
        "../scripts/figures_trials.py"
