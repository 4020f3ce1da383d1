from sixdof.ground_truth import ground_truth_job
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    ground_truth_job(snakemake.input.raw, snakemake.input.kinect, snakemake.input.sync, snakemake.input.objcal,
                     snakemake.output, snakemake.params.max_gap_frames, smooth_ms=snakemake.params.smooth_ms,
                     smooth_order=snakemake.params.smooth_order,
                     smooth_candidates_ms=snakemake.params.smooth_candidates, log=log)
