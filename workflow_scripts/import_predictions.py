from sixdof.runlog import log_to
from sixdof.tracking import run_import_job

with log_to(snakemake.log[0]) as log:
    run_import_job(snakemake.params.entry, list(snakemake.input.stores), list(snakemake.input.csv),
                   list(snakemake.output), snakemake.params.evaluate, log=log)
