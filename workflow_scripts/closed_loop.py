from sixdof.closed_loop import run_closed_loop_job
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    run_closed_loop_job(snakemake.input.model, snakemake.input.store, snakemake.input.mesh, snakemake.input.info,
                        snakemake.output[0], snakemake.params.max_iterations, snakemake.params.pairs, log=log,
                        pose_samples=snakemake.params.pose_samples,
                        depth_check=snakemake.params.depth_check)
