from sixdof.capture import ingest_sessions
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    ingest_sessions(snakemake.input.raw, snakemake.output, log=log)
