from sixdof.runlog import log_to
from sixdof.tables import write_scores

with log_to(snakemake.log[0]) as log:
    rows = write_scores(snakemake.wildcards.tracker, list(snakemake.input.predictions), list(snakemake.input.stores),
                        snakemake.output[0])
    log.info("%d per-frame rows from %d sequences", len(rows), len(snakemake.input.predictions))
