# Workflow profile: Snakemake reads it for every run of this workflow (it sits next to
# the Snakefile), before the command line, which overrides it.
#
# The default ILP scheduler starts the CBC solver for every scheduling round; with
# hundreds of second-long jobs on a few cores that costs about a tenth of the run
# (docs/performance.md).  The greedy scheduler
# picks by priority and threads, all this workflow needs.
scheduler: greedy
