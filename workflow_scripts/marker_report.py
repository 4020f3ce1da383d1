from sixdof.accuracy import marker_report
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    df = marker_report(snakemake.input.markers, snakemake.input.truth, snakemake.input.depth,
                       snakemake.output.csv, snakemake.output.md)
    log.info("\n%s", df.to_string())
