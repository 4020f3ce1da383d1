from sixdof.formats import read_json
from sixdof.geometry import mm_to_m
from sixdof.runlog import log_to
from sixdof.trackers.tan2015 import train_forest

with log_to(snakemake.log[0]) as log:
    c = snakemake.params.tan2015
    log.info("%s", train_forest(snakemake.output[0], snakemake.input.mesh, read_json(snakemake.input.info)["width_m"],
                                grid=c["grid"], crop_px=c["crop_px"], dt_m=float(mm_to_m(c["dt_mm"])), dr_deg=c["dr_deg"],
                                n_train=c["n_train"], n_trees=c["n_trees"], seed=snakemake.params.seed,
                                threads=snakemake.threads))
