from sixdof.ground_truth import ground_truth
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    log.info("%s", ground_truth(snakemake.input.raw, snakemake.input.kinect, snakemake.input.sync,
                                snakemake.input.objcal, snakemake.output[0], snakemake.params.max_gap_frames,
                                smooth_ms=snakemake.params.smooth_ms,
                                smooth_order=snakemake.params.smooth_order))
