from sixdof.capture import pivot_calibration
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    out = pivot_calibration(snakemake.input.raw, snakemake.output[0])
    log.info("mean radius error %.3f mm, board fit rms %.3f mm", out["mean_radius_error_mm"], out["board_fit_rms_mm"])
