from sixdof.capture import detect_board_corners
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    log.info("%s", detect_board_corners(snakemake.input.raw, snakemake.output[0]))
