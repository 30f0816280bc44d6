# Workflow profile: Snakemake reads it for every run of this workflow (it sits next to
# the Snakefile), before the command line, which overrides it.
#
# The default ILP scheduler starts the CBC solver for every scheduling round; with
# hundreds of second-long jobs on a few cores that costs about a tenth of the run
# (benchmarks/bench_workflow.py: 270 s -> 245 s on 2 cores).  The greedy scheduler
# picks by priority and threads, all this workflow needs.
scheduler: greedy
