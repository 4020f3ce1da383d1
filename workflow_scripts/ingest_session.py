from sixdof.capture import ingest_session
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    log.info("%s", ingest_session(snakemake.input[0], snakemake.output[0]))
