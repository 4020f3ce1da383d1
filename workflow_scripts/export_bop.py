from sixdof.exchange import export_bop
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    meshes = dict(zip(snakemake.params.objects, snakemake.input.meshes))
    log.info("%s", export_bop(snakemake.input.stores, meshes, snakemake.output[0], threads=snakemake.threads))
