from sixdof.runlog import log_to
from sixdof.training import export_pretrained

with log_to(snakemake.log[0]) as log:
    prov = export_pretrained(snakemake.input[0], snakemake.output[0], snakemake.params.config_files)
    log.info("exported %s: commit %s%s, %d samples seen, validation correlation %s", snakemake.input[0],
             prov["commit"], " (uncommitted changes)" if prov["dirty"] else "", prov["samples_seen"],
             prov["val_correlation"])
