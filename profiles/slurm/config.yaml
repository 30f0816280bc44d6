# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm; pip install
# 'headsway[slurm]').  Run from the repository root:
#
#     snakemake --profile profiles/slurm
#
# Put your site's account and partition in your own copy (or on the command line):
#     default-resources: [..., "slurm_account=<account>", "slurm_partition=<partition>"]
# (a cluster without accounts: keep headsway-slurm-no-account).  docs/cluster.md.
# the official snakemake-executor-plugin-slurm, with a SLURM job's members run side by side
# in one Snakemake on its node (src/snakemake_executor_plugin_headsway_slurm; the official
# settings under the prefix headsway-slurm-)
executor: headsway-slurm
# at most this many SLURM jobs queued or running at once
jobs: 20
# the CPUs of one node: a group job (below) never requests more; the members of a group
# that do not fit run one after another inside it.  Raise it to your nodes' size.
cores: 2
scheduler: greedy
# without an accounting database (slurmdbd) `sacct` fails: track jobs with squeue, which
# needs the cluster's MinJobAge long enough for finished jobs to stay visible (>= 300 s)
headsway-slurm-status-command: squeue
headsway-slurm-no-account: true
# status checks (one squeue for all the run's jobs): the first 1 s after a submission, then
# at most every 5 s (the official plugin's waits grow to 180 s, and a SLURM job's end
# waits that long to be seen); on a busy shared controller raise the latter
headsway-slurm-init-seconds-before-status-checks: 1
headsway-slurm-max-seconds-between-status-checks: 10
latency-wait: 30
# Requests measured from the benchmark files of the default config's clean run
# (python benchmarks/slurm_resources.py results/benchmarks): twice the largest resident
# memory, three times the longest job, the rule's threads; the SLURM test checks that its
# own run stays within them.  Sub-second jobs can end before the first benchmark sample:
# 200 MB is the floor (a Python, numpy and headsway process: 30-150 MB).
default-resources:
  - mem_mb=200
  - runtime=5
  - cpus_per_task=1
set-resources:
  ingest: {mem_mb: 200, runtime: 1, cpus_per_task: 1}
  angles: {mem_mb: 200, runtime: 1, cpus_per_task: 1}
  frf: {mem_mb: 200, runtime: 1, cpus_per_task: 1}
  fit: {mem_mb: 300, runtime: 1, cpus_per_task: 1}
  # the cohort-sized jobs' times grow with the cohort (0.35 s and 0.6-0.9 s a subject:
  # 35 s and 63-90 s at 100 subjects): limits for about 1000 subjects
  simulate_cohort: {mem_mb: 800, runtime: 20, cpus_per_task: 2}
  recovery_fit: {mem_mb: 800, runtime: 45, cpus_per_task: 2}
  statistics: {mem_mb: 300, runtime: 1, cpus_per_task: 1}
  frf_statistics: {mem_mb: 300, runtime: 1, cpus_per_task: 1}
  frf_between: {mem_mb: 300, runtime: 1, cpus_per_task: 1}
  figure_parameters: {mem_mb: 400, runtime: 1, cpus_per_task: 1}
  figures_trials: {mem_mb: 500, runtime: 1, cpus_per_task: 2}
  export: {mem_mb: 400, runtime: 1, cpus_per_task: 1}
# Groups: a SLURM job must last long enough to be worth its scheduling.  A trial's chain
# (ingest -> angles -> frf -> its four fits, ~3 s) is one group; `group-components` puts
# that many trials in one SLURM job (76 trials -> 8 jobs).  The cohort-level summaries
# (tables, statistics, figures, report) are one more group.  A group requests the sum of
# the members it runs side by side (at most `cores`) and the sum of their runtimes in series.
groups:
  ingest: trial
  angles: trial
  frf: trial
  fit: trial
  collect_fits: summary
  collect_recovery: summary
  recovery_fit: recovery
  excluded: summary
  statistics: summary
  between_cohorts: summary
  population: summary
  population_between: summary
  frf_statistics: summary
  frf_between: summary
  figure_prts: summary
  figure_frf: summary
  figure_frf_between: summary
  figure_parameters: summary
  figure_population: summary
  figure_errors: summary
  figure_recovery: summary
  figures_trials: summary
  report: summary
  export: summary
group-components:
  trial: 10
  recovery: 100
  summary: 100
