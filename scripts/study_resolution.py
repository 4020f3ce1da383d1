#!/usr/bin/env python
"""How small a pose change can a trained network see? Two measures, on a finished run's models.

1. **Held-out pairs.** One network step on the pairs of a ``--store`` that neither the model nor
   the model it was fine-tuned from trained on (:func:`sixdof.closed_loop.held_out_indices`, as
   the closed loop takes them): the model's validation split of a store it trained on, every
   pair of a store it never saw. With the predicted
   pose change :math:`(\\Delta t_p, \\Delta R_p)` and the pair's :math:`(\\Delta t, \\Delta R)`,
   the residuals are :math:`\\lVert \\Delta t_p - \\Delta t \\rVert` (mm) and the geodesic angle
   of :math:`\\Delta R_p^T \\Delta R` (degrees): :func:`sixdof.metrics.pose_errors` of the two
   changes applied to the identity (:func:`sixdof.geometry.apply_pose_change`). They are binned
   by the true rotation angle, next to the residual of predicting no change (the true change's
   own size): where the network's residual is above that, a tracker that keeps its estimate does
   better than one that takes the step.
2. **Captured frames** (``--sequences``). On the run's packaged sequences of the store's object,
   one network step from the ground truth ``--lag`` frames back (1: the previous frame, the
   start a tracker has that followed the object exactly; more: the start of one that stood
   still that long; frames whose ground truth and that frame's are valid): the predicted turn,
   the true turn between the two poses, the cosine between their rotation vectors, and the share
   of steps that bring the rotation (translation) nearer to the frame's ground truth than the
   start is. And whether the step's error is a bias or a jitter: with the error of frame i,
   :math:`e_i = (t_p - t_{gt}, \log(R_p R_{gt}^T))` in the camera frame (mm, degrees; the
   rotation's error is small enough for its rotation vectors to add), the length of its mean
   over the sequence's frames, :math:`\lVert \bar e \rVert`, against its spread about that
   mean, :math:`\sqrt{\overline{\lVert e_i - \bar e \rVert^2}}`. A bias that stays from frame
   to frame is what no average over the network's response (pose samples, a filter) takes out.

It reads the benchmark's sequences, so it is a study tool, never a stage of the workflow
(docs/tracking.md, "The rotation floor"):

    .venv/bin/python scripts/study_resolution.py --run /path/to/run --store results/synth/dragon-paper-dt30-dr20.zarr \\
        --models specific_dragon garon2017_dragon generic --sequences occlusion_0 occlusion_h_45 occlusion_v_45
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

BINS_DEG = (0.0, 3.0, 6.0, 10.0, 20.0, np.inf)   # true rotation angle bins of the held-out table
BIN_NAMES = [f"[{lo:g}, {hi:g})" for lo, hi in zip(BINS_DEG[:-1], BINS_DEG[1:])]
SMALL_DT_MM = 10.0                               # translation residual over pairs moving less than this


def held_out(model_dir: Path, run: Path, store: Path, threads: int) -> dict:
    """Residuals of one step of the model on the held-out pairs of ``store`` (module docstring, 1)."""
    import torch

    from sixdof.closed_loop import held_out_indices
    from sixdof.formats import read_json
    from sixdof.geometry import apply_pose_change
    from sixdof.metrics import pose_errors
    from sixdof.synth import decode_labels, open_pairs
    from sixdof.training import input_tensors, load_model

    torch.set_num_threads(threads)
    net, meta = load_model(model_dir)
    init = (meta["training"].get("init") or {}).get("model")
    init_meta = read_json(run / init / "model.json") if init else None
    g = open_pairs(store)
    n = int(g.attrs["n_pairs"])
    spec = g.attrs["spec"]
    keep = np.zeros(n, bool)
    keep[held_out_indices(meta, dict(g.attrs), init_meta)] = True   # neither the model nor its start trained on them
    split = "never trained on" if keep.all() else "validation split"
    preds, labels = [], []
    with torch.inference_mode():
        for start in range(0, n, 512):  # contiguous blocks, the held-out rows kept
            sl, k = slice(start, min(n, start + 512)), keep[start:start + 512]
            if not k.any():
                continue
            xa, xb = input_tensors(*(g[a][sl][k] for a in ("rgb_a", "depth_a", "rgb_b", "depth_b")),
                                   meta["mean"], meta["std"], "cpu")
            preds.append(net(xa, xb).numpy())
            labels.append(g["label"][sl][k])
    dt_p, rv_p = decode_labels(np.concatenate(preds), meta["dt_m"], np.deg2rad(meta["dr_deg"]))
    dt_y, rv_y = decode_labels(np.concatenate(labels), spec["dt_m"], np.deg2rad(spec["dr_deg"]))
    eye = np.repeat(np.eye(4)[None], int(keep.sum()), 0)
    true = apply_pose_change(eye, dt_y, rv_y)
    res_mm, res_deg = pose_errors(apply_pose_change(eye, dt_p, rv_p), true)
    size_mm, size_deg = pose_errors(eye, true)
    rows = []
    for name, lo, hi in zip(BIN_NAMES, BINS_DEG[:-1], BINS_DEG[1:]):
        s = (size_deg >= lo) & (size_deg < hi)
        rows.append({"bin": name, "pairs": int(s.sum()),
                     "residual_deg": float(np.median(res_deg[s])) if s.any() else float("nan"),
                     "no_step_deg": float(np.median(size_deg[s])) if s.any() else float("nan")})
    small = size_mm < SMALL_DT_MM
    return {"split": split, "pairs": int(keep.sum()), "bins": rows,
            "small_dt_residual_mm": float(np.median(res_mm[small])) if small.any() else float("nan"),
            "small_dt_no_step_mm": float(np.median(size_mm[small])) if small.any() else float("nan")}


def captured(model_dir: Path, run: Path, obj: str, sequences, threads: int, lag: int = 1) -> list:
    """One step of the model from the ground truth ``lag`` frames back on captured frames (module
    docstring, 2); one row per sequence."""
    import torch
    import yaml
    from snakemake.utils import validate

    from sixdof.formats import read_json
    from sixdof.geometry import m_to_mm, pose_change_between
    from sixdof.metrics import pose_errors
    from sixdof.objects import read_objects_sheet
    from sixdof.protocols import sequence_frames
    from sixdof.sequences import open_sequence
    from sixdof.trackers.render_compare import DeepTracker

    torch.set_num_threads(threads)
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    validate(cfg, str(Path(__file__).resolve().parents[1] / "src/sixdof/schemas/config.schema.yaml"))
    sheet = read_objects_sheet(run / cfg["objects_sheet"])
    width_m = read_json(run / f"results/objects/{obj}/model_info.json")["width_m"]
    tracker = DeepTracker(model_dir, run / sheet.loc[obj, "mesh_path"], width_m, iterations=1)
    rows = []
    for name in sequences:
        path = run / "results/sequences" / obj / f"{name}.zarr"
        if not path.is_dir():
            raise SystemExit(f"{path}: no packaged sequence {name} of {obj} in this run")
        seq = open_sequence(path)
        gt, valid = seq.poses, seq.valid
        turn, true_turn, cos, rot_helps, t_helps, err = [], [], [], [], [], []
        for f in sequence_frames(seq):
            i = f.index
            if i < lag or not (valid[i] and valid[i - lag]):
                continue
            start = gt[i - lag]
            new, _ = tracker.predict(f, start)
            _, rv_p = pose_change_between(start, new)
            _, rv_y = pose_change_between(start, gt[i])
            turn.append(np.rad2deg(np.linalg.norm(rv_p)))
            true_turn.append(np.rad2deg(np.linalg.norm(rv_y)))
            cos.append(float(rv_p @ rv_y / max(np.linalg.norm(rv_p) * np.linalg.norm(rv_y), 1e-12)))
            stay_mm, stay_deg = pose_errors(start, gt[i])
            step_mm, step_deg = pose_errors(new, gt[i])
            rot_helps.append(step_deg < stay_deg)
            t_helps.append(step_mm < stay_mm)
            e_t, e_r = pose_change_between(gt[i], new)
            err.append(np.r_[m_to_mm(e_t), np.rad2deg(e_r)])
        rows.append({"sequence": name, "frames": len(turn), "turn_deg": float(np.median(turn)),
                     "true_turn_deg": float(np.median(true_turn)), "cos": float(np.median(cos)),
                     "rotation_helps": float(np.mean(rot_helps)), "translation_helps": float(np.mean(t_helps)),
                     **bias_and_spread(np.array(err))})
    return rows


def bias_and_spread(err) -> dict:
    """``err`` (F, 6): per-frame step errors (mm, degrees; module docstring, 2): the length of
    their mean and their RMS spread about it, translation and rotation apart."""
    if len(err) == 0:
        return dict.fromkeys(("bias_mm", "spread_mm", "bias_deg", "spread_deg"), float("nan"))
    out = {}
    for key, part in (("mm", err[:, :3]), ("deg", err[:, 3:])):
        mean = part.mean(axis=0)
        out[f"bias_{key}"] = float(np.linalg.norm(mean))
        out[f"spread_{key}"] = float(np.sqrt(np.mean(np.sum((part - mean) ** 2, axis=1))))
    return out


def model_folder(run: Path, name: str) -> Path:
    """A model given on the command line: a folder, or a model name under the run's results/models."""
    return Path(name) if Path(name).is_dir() else run / "results/models" / name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", required=True, help="a finished run's directory")
    ap.add_argument("--store", required=True, help="a pair store of the run (relative to --run)")
    ap.add_argument("--models", nargs="+", required=True, help="model folders under results/models of the run, or paths")
    ap.add_argument("--sequences", nargs="*", default=[], help="packaged sequences of the store's object")
    ap.add_argument("--lag", type=int, default=1, help="captured frames: start from the ground truth this many frames back")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", help="also write the figures to this JSON file")
    a = ap.parse_args()
    if a.lag < 1:
        ap.error(f"--lag must be at least 1, got {a.lag}")
    run = Path(a.run).resolve()
    store = run / a.store
    if not store.is_dir():
        ap.error(f"{store}: no pair store")
    from sixdof.synth import open_pairs

    obj = open_pairs(store).attrs["object"]
    heads = [f"rotation {b} deg" for b in BIN_NAMES]
    print(f"Held-out pairs of {a.store} ({obj}): median residual of one network step, degrees "
          f"(in brackets: of no step); translation residual over pairs moving under {SMALL_DT_MM:g} mm\n")
    print("| model | pairs | " + " | ".join(heads) + " | translation mm |")
    print("|---|---|" + "---|" * len(heads) + "---|")
    out = {"store": a.store, "object": obj, "lag": a.lag, "held_out": {}, "captured": {}}
    for m in a.models:
        h = out["held_out"][m] = held_out(model_folder(run, m), run, store, a.threads)
        cells = [f"{r['residual_deg']:.2f} ({r['no_step_deg']:.2f}), n {r['pairs']}" for r in h["bins"]]
        print(f"| {m} | {h['pairs']} ({h['split']}) | " + " | ".join(cells)
              + f" | {h['small_dt_residual_mm']:.1f} ({h['small_dt_no_step_mm']:.1f}) |")
    if a.sequences:
        print(f"\nCaptured frames of {obj}: one network step from the ground truth {a.lag} frame(s) back (medians; "
              "helps: the share of steps nearer the frame's ground truth than their start)\n")
        print("| model | sequence | frames | predicted turn deg | true turn deg | cosine | rotation helps | translation helps "
              "| step error: bias / spread mm | bias / spread deg |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for m in a.models:
            out["captured"][m] = captured(model_folder(run, m), run, obj, a.sequences, a.threads, a.lag)
            for r in out["captured"][m]:
                print(f"| {m} | {r['sequence']} | {r['frames']} | {r['turn_deg']:.2f} | {r['true_turn_deg']:.2f} | "
                      f"{r['cos']:+.2f} | {100 * r['rotation_helps']:.0f} % | {100 * r['translation_helps']:.0f} % | "
                      f"{r['bias_mm']:.2f} / {r['spread_mm']:.2f} | {r['bias_deg']:.2f} / {r['spread_deg']:.2f} |")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
