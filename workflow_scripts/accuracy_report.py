from pathlib import Path

from sixdof.accuracy import accuracy_report
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    objs, seqs = snakemake.params.objects, snakemake.params.sequences
    objcal = dict(zip(objs, snakemake.input.objcal))
    gt = {(o, s): p for (o, s), p in zip([(o, s) for o in objs for s in seqs], snakemake.input.gt)}
    df = accuracy_report(Path(snakemake.input.truth[0]).parent, snakemake.input.sync, snakemake.input.kinect,
                         snakemake.input.pivot, snakemake.input.depth, objcal, gt,
                         snakemake.output.csv, snakemake.output.md)
    log.info("\n%s", df.to_string())
