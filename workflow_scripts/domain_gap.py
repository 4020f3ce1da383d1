from sixdof.domain_gap import run_job
from sixdof.runlog import log_to

with log_to(snakemake.log[0]) as log:
    i, p = snakemake.input, snakemake.params
    n = len(p.objects)
    seqs = [list(i.sequences)[k * p.n_sequences:(k + 1) * p.n_sequences] for k in range(n)]
    df = run_job(p.objects, list(i.pairs), seqs, list(i.meshes), list(i.infos), p.crop_px, p.margin,
                 snakemake.output.csv, snakemake.output.md)
    log.info("%s", df.to_string())
