#!/usr/bin/env python
"""What limits the out-of-plane rotations (rx, ry)? Held-out correlation per output against the
samples seen, for several crop sizes and network widths, each trained for the same CPU time.

For every ``crop:width`` setting: a pair store of the object at that crop (the real generator,
the default augmentations; its time is not counted), then the real network trained with Adam and
the cosine schedule for ``--budget-s`` seconds of CPU time of this process (fair under
contention) on ``--threads`` threads, the
Pearson correlation of each output on a fixed held-out split measured at regular points. Writes
a JSON of the curves and a plot.

    .venv/bin/python scripts/study_rotation.py --object dragon --settings 48:0.25,64:0.25,48:0.5 --budget-s 240
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", default="dragon")
    ap.add_argument("--settings", default="48:0.25,64:0.25,48:0.5", help="crop_px:width, comma-separated")
    ap.add_argument("--pairs", type=int, default=6000)
    ap.add_argument("--budget-s", type=float, default=240.0)
    ap.add_argument("--points", type=int, default=6, help="evaluations along the budget")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--processes", type=int, default=2, help="pair-generator processes")
    ap.add_argument("--backgrounds", default="results/synth/backgrounds.npz")
    ap.add_argument("--out", default="results/benchmarks/rotation_study.json")
    args = ap.parse_args()

    import numpy as np
    import torch

    from sixdof.meshes import load_mesh, mesh_info
    from sixdof.networks import build
    from sixdof.objects import read_objects_sheet
    from sixdof.synth import PairSpec, synthesize
    from sixdof.training import OUTPUTS, PairData, learning_rate, output_correlations, to_tensors

    torch.set_num_threads(args.threads)
    mesh = read_objects_sheet("data/objects.tsv").loc[args.object, "mesh_path"]
    width_m = mesh_info(load_mesh(mesh))["width_m"]
    bg = args.backgrounds if Path(args.backgrounds).is_file() else None
    curves = {}
    with tempfile.TemporaryDirectory() as tmp:
        for setting in args.settings.split(","):
            crop, width = int(setting.split(":")[0]), float(setting.split(":")[1])
            store = Path(tmp) / f"{crop}.zarr"
            if not store.exists():
                synthesize(store, args.object, mesh, width_m, args.pairs, PairSpec(crop_px=crop), seed=0,
                           backgrounds_path=bg, processes=args.processes)
            data = PairData([store], 0.1, 0)
            val = list(data.batches("val", 256))
            torch.manual_seed(0)
            net = build({"architecture": "garon2018", "input_px": crop, "width": width})
            opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-6)
            # the schedule needs a step count: estimate it from a short timed run
            rng = np.random.default_rng(0)
            batches = data.batches("train", 64, rng)
            t_start, seen, step, points = time.process_time(), 0, 0, []
            total_steps, checks = None, []

            def evaluate(net=net, val=val, data=data):  # this iteration's model and data
                net.eval()
                P, Y = [], []
                with torch.no_grad():
                    for b in val:
                        xa, xb, y = to_tensors(b, data.mean, data.std, "cpu")
                        P.append(net(xa, xb).numpy())
                        Y.append(y.numpy())
                net.train()
                return output_correlations(np.concatenate(P), np.concatenate(Y))

            net.train()
            while True:
                try:
                    b = next(batches)
                except StopIteration:
                    rng = np.random.default_rng(len(points) + seen)
                    batches = data.batches("train", 64, rng)
                    continue
                if total_steps is None and step == 20:
                    per_step = (time.process_time() - t_start) / 20
                    total_steps = int(args.budget_s / per_step)
                    checks = set(np.linspace(total_steps / args.points, total_steps, args.points).astype(int).tolist())
                for g in opt.param_groups:
                    g["lr"] = learning_rate(step, total_steps or 10 ** 6, 1e-3) if total_steps else 1e-3 * (step + 1) / 20
                xa, xb, y = to_tensors(b, data.mean, data.std, "cpu")
                loss = torch.nn.functional.mse_loss(net(xa, xb), y)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                step += 1
                seen += len(y)
                if total_steps is not None and step in checks:
                    points.append({"step": step, "samples_seen": seen, "train_s": time.process_time() - t_start,
                                   **evaluate()})
                    print(setting, json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in points[-1].items()}))
                if total_steps is not None and step >= total_steps:
                    break
            curves[setting] = {"crop_px": crop, "width": width, "points": points}
    res = {"object": args.object, "pairs": args.pairs, "budget_s": args.budget_s, "threads": args.threads,
           "outputs": list(OUTPUTS), "curves": curves}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), dpi=100, sharey=True)
    for ax, keys in zip(axes, (("tx", "ty"), ("tz", "rz"), ("rx", "ry"))):
        for setting, c in curves.items():
            x = [p["samples_seen"] for p in c["points"]]
            ax.plot(x, [np.mean([p[k] for k in keys]) for p in c["points"]], "o-", label=setting)
        ax.set_title(" / ".join(keys))
        ax.set_xlabel("samples seen")
    axes[0].set_ylabel("held-out correlation")
    axes[0].legend(title="crop:width")
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"))
    print(json.dumps({s: c["points"][-1] for s, c in curves.items()}, indent=1))


if __name__ == "__main__":
    main()
