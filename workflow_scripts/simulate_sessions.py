from sixdof.runlog import log_to
from sixdof.simulate import run_sessions_job

with log_to(snakemake.log[0]) as log:
    run_sessions_job(
        snakemake.params.sessions,
        snakemake.input.get("meshes", []),  # the object's mesh file; none for the calibration sessions
        snakemake.output.raw,
        snakemake.output.truth,
        snakemake.output.contact,
        seed=snakemake.params.seed,
        cfg=snakemake.params.sim,
        other_meshes=snakemake.params.clutter,
        log=log,
    )
