from sixdof.runlog import log_to
from sixdof.tracking import run_track_job

with log_to(snakemake.log[0]) as log:
    p, o = snakemake.params, snakemake.output
    run_track_job(p.entry, snakemake.wildcards.object, list(snakemake.input.stores), list(o.predictions),
                  snakemake.input.mesh, snakemake.input.info, p.evaluate, model_dirs=list(snakemake.input.model),
                  iterations_files=list(snakemake.input.iterations),
                  threads=snakemake.threads, scores_out=o.scores, log=log)
