from sixdof.capture import kinect_calibration
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    out = kinect_calibration(snakemake.input.corners, snakemake.input.pivot, snakemake.input.sync,
                             snakemake.input.raw, snakemake.output[0])
    log.info("reprojection rmse %.3f px over %d points", out["reprojection_rmse_px"], out["n_points"])
