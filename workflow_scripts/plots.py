from sixdof.plots import write_plots
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    write_plots(list(snakemake.input), snakemake.params.labels, snakemake.output.occlusion, snakemake.output.speed,
                snakemake.output.jitter)
    log.info("plots of %d trackers", len(snakemake.input))
