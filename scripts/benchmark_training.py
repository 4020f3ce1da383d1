#!/usr/bin/env python
"""Speed of the training-data generator and of training, each next to its naive counterpart,
measured in the same run on this machine.

1. Pairs/s: the naive generator (one full-frame renderer call per image, then cropped; a single
   process, the default 4x multisampled renderer) against sixdof.synth.synthesize (tile atlases of
   the crop mesh, per-tile shading, worker processes), and against synthesize drawing the full
   mesh (the generator before crop meshes); same object, crop size and augmentations.
2. Training samples/s: the real loop (zarr store -> normalisation -> forward/backward/step)
   against the compute-only step on tensors already in memory.

    .venv/bin/python scripts/benchmark_training.py --object dragon --pairs 8192 --processes 2
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import tempfile
import time
from pathlib import Path


def naive_rate(object_id, mesh, width_m, spec_dict, backgrounds, n, queue):
    """In a fresh process (its own default renderer): pairs/s of the naive generator."""
    import numpy as np

    from sixdof.meshes import load_mesh
    from sixdof.render import get_renderer
    from sixdof.synth import Backgrounds, HandSprites, PairSpec, make_pairs_naive

    r = get_renderer()
    r.add_mesh("naive", load_mesh(mesh))
    spec = PairSpec(**spec_dict)
    bg = Backgrounds.load(backgrounds) if backgrounds else None
    hands = HandSprites(r, np.random.default_rng(1), S=spec.crop_px)
    make_pairs_naive(r, "naive", width_m, spec, np.random.default_rng(0), 2, bg, hands)  # warm up
    t0 = time.perf_counter()
    make_pairs_naive(r, "naive", width_m, spec, np.random.default_rng(0), n, bg, hands)
    queue.put(n / (time.perf_counter() - t0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", default="dragon")
    ap.add_argument("--pairs", type=int, default=8192)
    ap.add_argument("--naive-pairs", type=int, default=64)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--crop-px", type=int, default=48)
    ap.add_argument("--width", type=float, default=0.25)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--backgrounds", default="results/synth/backgrounds.npz")
    ap.add_argument("--out", default="results/benchmarks/training_speed.json")
    args = ap.parse_args()

    import numpy as np
    import torch

    from sixdof.meshes import load_mesh, mesh_info
    from sixdof.networks import build
    from sixdof.objects import read_objects_sheet
    from sixdof.synth import PairSpec, synthesize
    from sixdof.training import PairData, to_tensors

    sheet = read_objects_sheet("data/objects.tsv")
    mesh = sheet.loc[args.object, "mesh_path"]
    width_m = mesh_info(load_mesh(mesh))["width_m"]
    spec = PairSpec(crop_px=args.crop_px)
    bg = args.backgrounds if Path(args.backgrounds).is_file() else None
    res = {"object": args.object, "crop_px": args.crop_px, "backgrounds": bg, "cpu_threads": torch.get_num_threads()}

    q = mp.get_context("spawn").Queue()
    p = mp.get_context("spawn").Process(target=naive_rate, args=(args.object, mesh, width_m, spec.to_dict(), bg, args.naive_pairs, q))
    p.start()
    res["naive_pairs_per_s"] = q.get()
    p.join()
    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp) / "pairs.zarr"
        chunk, shard = 64, 256   # pairs per chunk and per shard (a worker's unit of work)
        for procs in sorted({1, args.processes}):
            done_at = []
            t0 = time.perf_counter()
            synthesize(store if procs == args.processes else Path(tmp) / f"p{procs}.zarr", args.object, mesh, width_m,
                       args.pairs, spec, seed=0, backgrounds_path=bg, processes=procs, chunk_pairs=chunk, shard_chunks=shard // chunk,
                       progress=lambda done, total, at=done_at: at.append(time.perf_counter()))
            res[f"ours_pairs_per_s_{procs}proc"] = args.pairs / (time.perf_counter() - t0)
            # steady state: the shards after each worker's first one (which carries its start-up)
            if len(done_at) > procs + 1:
                res[f"ours_steady_pairs_per_s_{procs}proc"] = (len(done_at) - procs - 1) * shard / (done_at[-2] - done_at[procs - 1])
        res["speedup"] = res[f"ours_pairs_per_s_{args.processes}proc"] / res["naive_pairs_per_s"]
        # the generator before crop meshes: the same, drawing the full mesh
        t0 = time.perf_counter()
        synthesize(Path(tmp) / "full.zarr", args.object, mesh, width_m, args.pairs, spec, seed=0, backgrounds_path=bg,
                   processes=args.processes, full_mesh=True)
        res[f"full_mesh_pairs_per_s_{args.processes}proc"] = args.pairs / (time.perf_counter() - t0)

        torch.set_num_threads(args.threads)
        data = PairData([store], 0.1, 0)
        net = build({"architecture": "garon2018", "input_px": args.crop_px, "width": args.width})
        opt = torch.optim.Adam(net.parameters(), lr=1e-3)
        net.train()

        def step(xa, xb, y):
            loss = torch.nn.functional.mse_loss(net(xa, xb), y)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()

        batches = list(data.batches("train", args.batch, np.random.default_rng(0)))
        tensors = [to_tensors(b, data.mean, data.std, "cpu") for b in batches]
        step(*tensors[0])  # warm up
        compute, loop = [], []
        for rep in range(2):  # the best of two of each, interleaved
            t0 = time.perf_counter()
            for t in tensors:
                step(*t)
            compute.append(sum(len(t[2]) for t in tensors) / (time.perf_counter() - t0))
            t0, n = time.perf_counter(), 0
            for b in data.batches("train", args.batch, np.random.default_rng(1 + rep)):
                step(*to_tensors(b, data.mean, data.std, "cpu"))
                n += len(b["label"])
            loop.append(n / (time.perf_counter() - t0))
        res["compute_only_samples_per_s"] = max(compute)
        res["training_loop_samples_per_s"] = max(loop)
        res["loop_over_compute"] = res["training_loop_samples_per_s"] / res["compute_only_samples_per_s"]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2))
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
