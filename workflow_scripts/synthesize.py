import json

from sixdof.plan import parse_dataset_name
from sixdof.runlog import log_to
from sixdof.synth import PairSpec, synthesize

# the worker processes are spawned: they import this file again, as __mp_main__
if __name__ == "__main__":
    with log_to(snakemake.log[0]) as log:
        i, p = snakemake.input, snakemake.params
        obj = parse_dataset_name(snakemake.wildcards.dataset)["object"]
        width_m = json.loads(open(i.info).read())["width_m"]
        attrs = synthesize(snakemake.output[0], obj, i.mesh, width_m, p.n_pairs, PairSpec(**p.spec), p.seed,
                           backgrounds_path=i.backgrounds, processes=snakemake.threads, chunk_pairs=p.chunk_pairs,
                           shard_chunks=p.shard_chunks,
                           progress=lambda done, total: log.info("shard %d/%d", done, total) if done % 10 == 0 or done == total else None)
        log.info("%d pairs of %s; channel mean %s, std %s", attrs["n_pairs"], obj, attrs["mean"], attrs["std"])
