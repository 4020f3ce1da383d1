#!/usr/bin/env python
"""Frames/s of every tracker on this machine, and the deep tracker next to its naive counterpart,
measured in the same run on one packaged sequence (frames preloaded, so store reading is not
counted; every render, crop and network iteration is).

- static, ICP (point-to-plane), Tan et al. 2015 (forest training reported apart);
- the deep tracker with each trained default model given (``--models``), also with ``--pose-samples``
  and, where config.yaml enables it, with the depth check (``evaluate.depth_check``), against the
  plain check in the same run (every iteration renders its three candidates, none stops a frame
  early), on the sequence and on a still one (``--still-sequence``), with the poses they agree on;
- the naive deep tracker: the same model, but each iteration renders the whole colour frame and
  crops it afterwards (how the release's training code makes a crop) instead of rendering the
  crop window directly;
- the paper-size network (garon2018, width 1, 150 px crops, untrained weights: timing only);
- the deep tracker's time per iteration, step by step (render, crop and shade, tensors, network).

    .venv/bin/python scripts/benchmark_trackers.py --object dragon --sequence interaction_translation \
        --models specific_dragon garon2017_dragon --threads 2 --out results/benchmarks/trackers.json
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml


def timed(tracker, frames, gt, valid, protocol="reset", poses=False):
    from sixdof.protocols import run_protocol

    res = run_protocol(tracker, frames, gt, valid, protocol)
    t = res["time_s"][~res["reset"] & np.isfinite(res["pose"][:, 0, 0])]
    out = {"frames": int(len(t)), "median_ms": 1000 * float(np.median(t)), "fps": float(1.0 / np.median(t))}
    if tracker.stats():
        out["steps"] = tracker.stats()
    return (out, res["pose"]) if poses else out


def deep_breakdown(tracker, frames, gt):
    """Median ms per iteration of each step of the deep tracker, at the previous frame's true pose."""
    import torch

    steps = {"render": [], "crop_and_shade": [], "to_tensors": [], "network": []}
    for i in range(1, len(frames)):
        f, pose = frames[i], gt[i - 1]
        t0 = time.perf_counter()
        tracker.crops.render(pose, f.intrinsics)
        t1 = time.perf_counter()
        a, da, b, db = tracker.inputs(f, pose[None])  # renders again, then crops and shades
        t2 = time.perf_counter()
        xa, xb = tracker.tensors(a, da, b, db)
        t3 = time.perf_counter()
        with torch.inference_mode():
            tracker.net(xa, xb)
        t4 = time.perf_counter()
        for k, v in zip(steps, (t1 - t0, (t2 - t1) - (t1 - t0), t3 - t2, t4 - t3)):
            steps[k].append(v)
    return {k: 1000 * float(np.median(v)) for k, v in steps.items()}


def naive_deep(model_dir, mesh, width_m, iterations):
    """The deep tracker whose crops come from full-frame renders."""
    from sixdof.camera import crop_image
    from sixdof.render import Light
    from sixdof.synth import DEFAULT_LIGHT, relative_depth
    from sixdof.trackers.render_compare import DeepTracker

    class NaiveDeep(DeepTracker):
        def render_inputs(self, frame, poses):
            (pose,) = poses  # one pose: the naive tracker samples none
            c = self.crops
            win = c.window(pose, frame.intrinsics)
            full = c.r.render([(c.key, pose)], frame.intrinsics, light=Light(**DEFAULT_LIGHT))  # lit, as make_pairs_naive
            rgb_b, d_b = c.observed(frame, win)
            z = pose[2, 3]
            dep = crop_image(full.depth, win, c.S)
            net_in = (crop_image(full.rgb, win, c.S)[None], relative_depth(dep, z)[None], rgb_b[None],
                      relative_depth(d_b, z)[None])
            return net_in, [win], dep[None], (dep > 0)[None], [d_b]

    return NaiveDeep(model_dir, mesh, width_m, iterations=iterations, name="naive")


def plain_checked_deep(model_dir, mesh, width_m, iterations, check_mm):
    """The deep tracker with the depth check done plainly: every iteration renders the three
    candidates in one call, and a frame runs all its iterations even once no step is kept."""
    from sixdof.trackers.render_compare import DeepTracker

    class PlainChecked(DeepTracker):
        def track(self, frame):
            pose = self.pose
            for _ in range(self.iterations):
                if not self.crops.observable(pose):
                    break
                _, pose = self.checked_step(frame, pose, self.predict(frame, pose)[0])  # nothing reused
            self.pose = pose
            return pose.copy()

    return PlainChecked(model_dir, mesh, width_m, iterations=iterations, depth_check_mm=check_mm, name="plain check")


def paper_size_model(out_dir, crop_px=150):
    import torch

    from sixdof.networks import build
    from sixdof.training import save_model

    torch.manual_seed(0)
    spec = {"architecture": "garon2018", "input_px": crop_px, "width": 1.0}
    net = build(spec)
    save_model(out_dir, net, {"network": spec, "objects": ["untrained"], "dt_m": 0.03, "dr_deg": 20.0, "margin": 0.1,
                              "crop_px": crop_px, "mean": [0.0] * 8, "std": [1.0] * 8, "sampler": "paper"})
    return out_dir


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", default="dragon")
    ap.add_argument("--sequence", default="interaction_translation")
    ap.add_argument("--still-sequence", default="stability_near_1",
                    help="a sequence of a still object, where the depth check's early stop counts most")
    ap.add_argument("--models", nargs="*", default=["specific_dragon", "garon2017_dragon"])
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--pose-samples", type=int, default=4,
                    help="also time the deep tracker with this many pose samples (evaluate.pose_samples; 1: skip)")
    ap.add_argument("--out", default="results/benchmarks/trackers.json")
    a = ap.parse_args()

    import torch
    from snakemake.utils import validate

    from sixdof.formats import SCHEMA_DIR
    from sixdof.protocols import sequence_frames
    from sixdof.sequences import open_sequence
    from sixdof.trackers import StaticTracker
    from sixdof.trackers.render_compare import DeepTracker, ICPTracker
    from sixdof.trackers.tan2015 import RandomForestTracker, train_forest

    torch.set_num_threads(a.threads)
    cfg = yaml.safe_load(Path("config.yaml").read_text())
    validate(cfg, str(SCHEMA_DIR / "config.schema.yaml"))  # the run's config, the schema's defaults filled in
    seq = open_sequence(f"results/sequences/{a.object}/{a.sequence}.zarr")
    frames = list(sequence_frames(seq))
    info = json.loads(Path(f"results/objects/{a.object}/model_info.json").read_text())
    mesh, width = info["mesh"], info["width_m"]
    gt, valid = seq.poses, seq.valid
    sq = open_sequence(f"results/sequences/{a.object}/{a.still_sequence}.zarr")
    still = (list(sequence_frames(sq)), sq.poses, sq.valid, "no_reset")
    out = {"sequence": f"{a.object}/{a.sequence}", "threads": a.threads, "iterations": a.iterations, "trackers": {}}
    R = out["trackers"]
    R["static"] = timed(StaticTracker(), frames, gt, valid)
    R["icp"] = timed(ICPTracker(mesh, width), frames, gt, valid)
    forest = Path(f"results/forests/tan2015_{a.object}")
    if not forest.is_dir():  # the run's forest (rule train_forest), else one fitted here the same way
        from sixdof.plan import forest_dataset, forest_settings

        c = forest_settings(cfg["evaluate"])
        t0 = time.perf_counter()
        forest = Path(tempfile.mkdtemp()) / "forest"
        train_forest(forest, Path("results/synth") / f"{forest_dataset(a.object, cfg['evaluate'])}.zarr", grid=c["grid"],
                     n_train=c["n_train"], n_trees=c["n_trees"], threads=1)
        out["tan2015_training_s"] = time.perf_counter() - t0
    R["tan2015"] = timed(RandomForestTracker(forest, mesh, width), frames, gt, valid)
    for m in a.models:
        d = Path(f"results/models/{m}")
        if d.is_dir():
            deep = DeepTracker(d, mesh, width, iterations=a.iterations)
            R[f"deep:{m}"] = timed(deep, frames, gt, valid)
            dc = cfg["evaluate"]["depth_check"]
            check = {"depth_check_mm": dc["truncation_mm"]} if dc["enabled"] else None
            if check:  # with config.yaml's depth check (evaluate.depth_check), and done plainly
                for name, (fr, g, v, proto) in {a.sequence: (frames, gt, valid, "reset"),
                                                 a.still_sequence: still}.items():
                    R[f"deep:{m}, depth check, {name}"], p1 = timed(
                        DeepTracker(d, mesh, width, iterations=a.iterations, **check), fr, g, v, proto, poses=True)
                    R[f"deep:{m}, plain depth check, {name}"], p2 = timed(
                        plain_checked_deep(d, mesh, width, a.iterations, check["depth_check_mm"]), fr, g, v, proto,
                        poses=True)
                    R[f"deep:{m}, depth check, {name}"]["max_pose_difference_from_plain"] = float(
                        np.nanmax(np.abs(p1 - p2)))
            if a.pose_samples > 1:  # at the offsets of config.yaml's evaluate.pose_samples
                ps = cfg["evaluate"]["pose_samples"]
                offsets = {"sample_mm": ps["mm"], "sample_deg": ps["deg"]}
                sampled = DeepTracker(d, mesh, width, iterations=a.iterations, pose_samples=a.pose_samples, **offsets)
                R[f"deep:{m}, {a.pose_samples} pose samples"] = timed(sampled, frames, gt, valid)
                if check:
                    checked = DeepTracker(d, mesh, width, iterations=a.iterations, pose_samples=a.pose_samples,
                                          **offsets, **check)
                    R[f"deep:{m}, {a.pose_samples} pose samples, depth check"] = timed(checked, frames, gt, valid)
            if m == a.models[0]:
                out["deep_ms_per_iteration"] = deep_breakdown(deep, frames, gt)
                R[f"naive deep:{m}"] = timed(naive_deep(d, mesh, width, a.iterations), frames, gt, valid)
    with tempfile.TemporaryDirectory() as tmp:
        big = paper_size_model(Path(tmp) / "paper")
        R["deep:paper-size (150 px, width 1, untrained)"] = timed(DeepTracker(big, mesh, width, iterations=a.iterations),
                                                                  frames, gt, valid)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"{'tracker':52s} {'ms/frame':>9s} {'fps':>7s}")
    for k, v in R.items():
        print(f"{k:52s} {v['median_ms']:9.1f} {v['fps']:7.1f}")
    if "tan2015_training_s" in out:
        print(f"Tan et al. forest training: {out['tan2015_training_s']:.1f} s")
    if "deep_ms_per_iteration" in out:
        print("deep tracker, ms per iteration:", ", ".join(f"{k} {v:.2f}" for k, v in out["deep_ms_per_iteration"].items()))


if __name__ == "__main__":
    main()
