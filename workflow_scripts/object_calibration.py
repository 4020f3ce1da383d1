from sixdof.capture import object_calibration
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    out = object_calibration(
        snakemake.input.raw, snakemake.input.mesh, snakemake.input.kinect, snakemake.input.sync,
        snakemake.input.depth, snakemake.input.get("manual"), snakemake.output.calib, snakemake.output.overlay,
        object_id=snakemake.wildcards.object, n_model_points=snakemake.params.n_points, seed=snakemake.params.seed,
    )
    log.info("ICP rms %.3f mm over %d frames", out["icp_rms_mm"], out["n_frames"])
