from sixdof.runlog import log_to
from sixdof.synth import backgrounds_from_folder, extract_backgrounds

with log_to(snakemake.log[0]) as log:
    make = extract_backgrounds if snakemake.params.simulated else backgrounds_from_folder
    log.info("%s", make(snakemake.input[0], snakemake.output[0]))
