from sixdof.packaging import sheet_stores
from sixdof.runlog import log_to
from sixdof.tracking import run_track_job

with log_to(snakemake.log[0]) as log:
    p, o, obj = snakemake.params, snakemake.output, snakemake.wildcards.object
    stores = sheet_stores(snakemake.input.sequences, obj, p.sequences)
    run_track_job(p.entry, obj, stores, list(o.predictions),
                  snakemake.input.mesh, snakemake.input.info, p.evaluate, model_dirs=list(snakemake.input.model),
                  iterations_files=list(snakemake.input.iterations),
                  threads=snakemake.threads, scores_out=o.scores, log=log)
