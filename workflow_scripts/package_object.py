from sixdof.packaging import package_object_job
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    i, o, p = snakemake.input, snakemake.output, snakemake.params
    package_object_job(
        i.raw, i.gt, i.kinect, i.sync, i.depth, i.objcal, i.mesh, o.stores, o.markers, o.sheets, p.seeds,
        out_csv=o.index, log=log,
        window_px=p.window_px, noise_mm=p.noise_mm, visibility_tol_m=p.tol_m, edge_px=p.edge_px, footprint_px=p.footprint_px, integration_ms=p.integration_ms,
        smooth_ms=p.smooth_ms, smooth_order=p.smooth_order, smooth_candidates_ms=p.smooth_candidates,
        frames_per_shard=p.frames_per_shard, config_hash=p.config_hash)
