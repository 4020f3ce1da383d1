from pathlib import Path

from sixdof.runlog import log_to
from sixdof.tables import write_tables

with log_to(snakemake.log[0]) as log:
    out = write_tables(list(snakemake.input.table3), list(snakemake.input.table2), snakemake.params.labels,
                       snakemake.params.settings, Path(snakemake.output.table3[0]).parent)
    log.info("wrote %s", ", ".join(map(str, out)))
