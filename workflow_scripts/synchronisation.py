from sixdof.capture import synchronisation
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    out = synchronisation(snakemake.input.corners, snakemake.input.pivot, snakemake.input.raw, snakemake.output[0],
                          search_s=snakemake.params.search_s)
    log.info("delta %.6f s, reprojection rmse %.3f px", out["delta_s"], out["rmse_px"])
