from sixdof.objects import gather_models_info
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    table = gather_models_info(snakemake.input, snakemake.output[0])
    log.info("%d objects", len(table))
