from sixdof.packaging import dataset_index
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    log.info("%d sequences", len(dataset_index(snakemake.input, snakemake.output[0])))
