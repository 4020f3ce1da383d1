from sixdof.capture import depth_correction
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    log.info("%s", depth_correction(snakemake.input.raw, snakemake.input.kinect, snakemake.input.sync, snakemake.output[0]))
