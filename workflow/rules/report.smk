# The excluded trials, the statistics and the report.


rule excluded:
    input:
        all_frfs,
    output:
        "results/excluded.tsv",
    log:
        "logs/excluded.log",
    conda:
        "../../envs/headsway.yaml"
    params:
        records=lambda w: [
            dict(r, path=f"results/trials/{c}/frf/{t}.tsv")
            for (c, t), r in TRIALS.items()
        ],
        code=code_of("excluded"),
    script:
        "../scripts/excluded.py"


rule report:
    input:
        unpack(report_inputs),
    output:
        report(
            "results/report.html",
            caption="../report/report.rst",
            category="Report",
        ),
    log:
        "logs/report.log",
    benchmark:
        "results/benchmarks/report/report.tsv"
    conda:
        "../../envs/headsway.yaml"
    params:
        fits={c: {v: f"results/fits/{c}/{v}.tsv" for v in VARIANTS} for c in COHORTS},
        statistics={
            c: {
                t: f"results/statistics/{c}/{t}.tsv"
                for t in (*STAT_TABLES, *FRF_TABLES)
            }
            for c in COHORTS
        },
        population={
            c: {
                v: {
                    "values": f"results/population/{c}/{v}.tsv",
                    "contrasts": f"results/population/{c}/{v}.contrasts.tsv",
                }
                for v in VARIANTS
            }
            for c in COHORTS
        },
        config=RUN_CONFIG,
        data=DATA_PROVENANCE,
        code=code_of("report"),
    script:
        "../scripts/report.py"
