from sixdof.predictions import export_release_predictions
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    export_release_predictions(list(snakemake.input.predictions), snakemake.output[0])
    log.info("%d sequences exported to %s", len(snakemake.input.predictions), snakemake.output[0])
