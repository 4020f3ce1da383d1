from sixdof.packaging import sheet_stores
from sixdof.runlog import log_to
from sixdof.tracking import run_import_job

with log_to(snakemake.log[0]) as log:
    o = snakemake.output
    stores = sheet_stores(snakemake.input.sequences, snakemake.wildcards.object, snakemake.params.sequences)
    run_import_job(snakemake.params.entry, stores, list(snakemake.input.csv),
                   list(o.predictions), snakemake.params.evaluate, scores_out=o.scores, log=log)
