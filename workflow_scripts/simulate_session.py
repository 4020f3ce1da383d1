from sixdof.runlog import log_to
from sixdof.simulate import run_session_job

with log_to(snakemake.log[0]) as log:
    summary = run_session_job(
        snakemake.wildcards.session,
        snakemake.input.meshes,
        snakemake.output.raw,
        snakemake.output.truth,
        snakemake.output.contact,
        seed=snakemake.params.seed,
        cfg=snakemake.params.sim,
        other_meshes=snakemake.params.clutter,
    )
    log.info("%s", summary)
