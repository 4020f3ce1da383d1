from sixdof.runlog import log_to
from sixdof.tracking import run_import_job

with log_to(snakemake.log[0]) as log:
    o = snakemake.output
    run_import_job(snakemake.params.entry, list(snakemake.input.stores), list(snakemake.input.csv),
                   list(o.predictions), snakemake.params.evaluate, scores_out=o.scores, log=log)
