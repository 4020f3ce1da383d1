#!/usr/bin/env python
"""Read and write throughput of a packaged zarr sequence against the naive PNG-folder layout
(the authors' release layout) and against the store's previous format version (1: Blosc on the
colour array, ``sixdof.sequences._image_codecs``), measured in the same run on the same frames,
the three readers interleaved in each repeat; and the release export
(``sixdof.exchange.export_release``: shard reads, PNGs encoded by --threads threads at
compression 1, zlib run-length strategy) against the naive export (frame by frame, one atomic PNG
write at a time, OpenCV's default compression 3), which also writes the PNG folder the read test
uses. Both exports read the store written here in the current format.

    .venv/bin/python scripts/benchmark_sequences.py results/sequences/dog/interaction_hard.zarr
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import cv2

from sixdof.exchange import export_release
from sixdof.images import write_png
from sixdof.sequences import FORMAT_VERSION, open_sequence, write_sequence


def naive_export(store, out_dir: Path) -> Path:
    """The release's frames written the naive way: one frame read, one PNG written (atomically,
    compression 3) at a time."""
    seq = open_sequence(store)
    out_dir.mkdir(parents=True)
    for i in range(len(seq)):
        write_png(out_dir / f"{i}.png", seq.rgb(i))
        write_png(out_dir / f"{i}d.png", seq.depth_mm(i))
    return out_dir


def du(path: Path) -> int:
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("store")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default="results/benchmarks/sequence_io.json")
    args = ap.parse_args()
    src = open_sequence(args.store)
    n = len(src)
    rgb, depth = src.rgb(slice(None)), src.depth_mm(slice(None))
    extra = {"depth_corrected_mask": src.group["depth_corrected_mask"][...]}
    res = {"store": args.store, "frames": n, "image": list(rgb.shape[1:3])}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        stores = {}
        keys = {FORMAT_VERSION: "zarr", 1: "zarr_v1"}  # format version -> prefix of its results
        for version, key in keys.items():
            t = []
            for k in range(args.repeat):
                p = tmp / f"v{version}_{k}.zarr"
                t0 = time.perf_counter()
                write_sequence(p, rgb, depth, src.poses, src.valid, src.timestamps, src.intrinsics, src.attrs, extra,
                               format_version=version)
                t.append(time.perf_counter() - t0)
            stores[version] = tmp / f"v{version}_0.zarr"
            res[f"{key}_write_fps"] = n / min(t)
            res[f"{key}_bytes"] = du(stores[version])
        t, t_new = [], []
        for k in range(args.repeat):
            t0 = time.perf_counter()
            naive_export(stores[FORMAT_VERSION], tmp / f"png{k}")
            t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            export_release(stores[FORMAT_VERSION], tmp / f"export{k}", threads=args.threads)
            t_new.append(time.perf_counter() - t0)
        res["png_write_fps"] = n / min(t)
        res["export_naive_fps"] = n / min(t)
        res["export_fps"] = n / min(t_new)
        res["export_speedup"] = min(t) / min(t_new)
        res["export_threads"] = args.threads
        png_dir = tmp / "png0"
        res["png_bytes"] = du(png_dir)
        res["export_png_bytes"] = sum(du(p) for p in (tmp / "export0").iterdir() if p.is_dir())
        times = {k: [] for k in ("zarr_read", "zarr_block_read", "zarr_v1_read", "zarr_v1_block_read", "png_read")}
        for _ in range(args.repeat):
            for version, key in keys.items():
                s = open_sequence(stores[version])
                t0 = time.perf_counter()
                for i in range(n):
                    s.rgb(i), s.depth_mm(i)
                times[f"{key}_read"].append(time.perf_counter() - t0)
                s = open_sequence(stores[version])
                t0 = time.perf_counter()
                for _block in s.blocks():  # a shard at a time: how the trackers and the exports read
                    pass
                times[f"{key}_block_read"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            for i in range(n):
                cv2.imread(str(png_dir / f"{i}.png"), cv2.IMREAD_COLOR)
                cv2.imread(str(png_dir / f"{i}d.png"), cv2.IMREAD_UNCHANGED)
            times["png_read"].append(time.perf_counter() - t0)
        for k, v in times.items():
            res[f"{k}_fps"] = n / min(v)
        res["block_read_vs_png"] = res["zarr_block_read_fps"] / res["png_read_fps"]
        res["bytes_vs_png"] = res["zarr_bytes"] / res["png_bytes"]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    print(f"{n} frames of {res['image'][1]}x{res['image'][0]}")
    print(f"{'':22s} {'write fps':>10s} {'read fps':>10s} {'block fps':>10s} {'MiB':>8s}")
    for version, key in keys.items():
        print(f"{f'zarr (version {version})':22s} {res[key + '_write_fps']:10.1f} {res[key + '_read_fps']:10.1f} "
              f"{res[key + '_block_read_fps']:10.1f} {res[key + '_bytes'] / 2**20:8.1f}")
    print(f"{'PNG folder':22s} {res['png_write_fps']:10.1f} {res['png_read_fps']:10.1f} {'':10s} {res['png_bytes'] / 2**20:8.1f}")
    print(f"store against the PNG folder: {res['block_read_vs_png']:.2f}x the read speed (a shard at a time), "
          f"{res['bytes_vs_png']:.2f}x the size")
    print(f"release export: naive {res['export_naive_fps']:.1f} frames/s, ours {res['export_fps']:.1f} frames/s "
          f"({args.threads} threads): {res['export_speedup']:.2f}x; {res['export_png_bytes'] / 2**20:.1f} MiB")


if __name__ == "__main__":
    main()
