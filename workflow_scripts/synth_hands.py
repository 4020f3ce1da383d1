from sixdof.runlog import log_to
from sixdof.synth import hand_sprite_bank

with log_to(snakemake.log[0]) as log:
    log.info("%s", hand_sprite_bank(snakemake.output[0], snakemake.params.crop_px, snakemake.params.seed))
