# Figures (PNG for the report, SVG vector): Fig. 5 and Fig. 6 analogues, parameter
# distributions, paired errors, true against fitted, and one figure per trial.


rule figure_prts:
    input:
        lambda w: [
            f"results/trials/{config['reference_cohort']}/angles/{t}.tsv.gz"
            for t in trials_of(config["reference_cohort"])
        ],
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
        stimulus=PLAIN["stimulus"],
        frf=PLAIN["frf"],
        code=code_of("figure_prts"),
    script:
        "../scripts/figure_prts.py"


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
        code=code_of("figure_frf"),
    script:
        "../scripts/figure_frf.py"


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
        code=code_of("figure_frf_between"),
    script:
        "../scripts/figure_frf_between.py"


# One job per cohort draws every variant's figure: seaborn's import (scipy.stats) costs
# more than drawing all of them (README, Performance).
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
        variants=PLAIN["variants"],
        code=code_of("figure_parameters"),
    script:
        "../scripts/figure_parameters.py"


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
        code=code_of("figure_errors"),
    script:
        "../scripts/figure_errors.py"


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
        variant=REFERENCE_VARIANT,
        alpha=SETTINGS.statistics.alpha,
        code=code_of("figure_population"),
    script:
        "../scripts/figure_population.py"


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
        variants=PLAIN["variants"],
        code=code_of("figure_recovery"),
    script:
        "../scripts/figure_recovery.py"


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
