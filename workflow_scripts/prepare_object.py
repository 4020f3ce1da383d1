from sixdof.objects import prepare_object
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    info = prepare_object(
        snakemake.input.mesh,
        snakemake.output.info,
        snakemake.output.points,
        snakemake.output.preview,
        object_id=snakemake.wildcards.object,
        n_points=snakemake.params.n_points,
        seed=snakemake.params.seed,
        preview_px=snakemake.params.preview_px,
    )
    log.info("%s: diameter %.1f mm, %d faces", info["id"], info["diameter_m"] * 1000, info["n_faces"])
