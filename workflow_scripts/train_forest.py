from sixdof.runlog import log_to
from sixdof.trackers.tan2015 import run_forest_job

with log_to(snakemake.log[0]) as log:
    log.info("%s", run_forest_job(snakemake.params.tan2015, snakemake.input.pairs, snakemake.output[0],
                                  snakemake.params.seed, snakemake.threads))
