from sixdof.exchange import import_release
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    log.info("%s", import_release(snakemake.input[0], snakemake.output[0]))
