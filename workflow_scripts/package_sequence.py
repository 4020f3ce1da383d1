from sixdof.packaging import package_sequence
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    i, p = snakemake.input, snakemake.params
    log.info("%s", package_sequence(
        i.raw, i.kinect, i.sync, i.depth, i.objcal, i.gt, i.mesh, snakemake.output.store, snakemake.output.markers,
        snakemake.output.sheet, window_px=p.window_px, noise_mm=p.noise_mm, visibility_tol_m=p.tol_m, edge_px=p.edge_px, integration_ms=p.integration_ms,
        smooth_ms=p.smooth_ms, smooth_order=p.smooth_order, seed=p.seed,
        frames_per_shard=p.frames_per_shard, config_hash=p.config_hash))
