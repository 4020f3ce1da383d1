from sixdof.runlog import log_to
from sixdof.training import models_report

with log_to(snakemake.log[0]) as log:
    df = models_report(dict(zip(snakemake.params.names, snakemake.input)), snakemake.output.csv, snakemake.output.md)
    log.info("%d models reported", len(df))
