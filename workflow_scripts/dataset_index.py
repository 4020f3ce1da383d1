from sixdof.packaging import sequence_sheet
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    log.info("%d sequences", len(sequence_sheet(snakemake.input, snakemake.output[0])))
