#!/usr/bin/env python
"""Fine-tune one deep model from the committed pretrained model on a finished run's pair stores (or
take a trained model as it is), run it on the run's packaged sequences of the given objects under
the paper's protocols, and print Table 3 of it next to the run's Static row, those objects' frames
pooled. For studies of the fine-tuning recipe (docs/training_pairs.md); it reads the benchmark's
sequences, so it is a study tool, never a stage of the workflow.

    .venv/bin/python scripts/study_finetune.py --run /path/to/run --name multi_b --objects dragon dog lego \\
        --eval dragon dog lego --pairs 9000
    .venv/bin/python scripts/study_finetune.py --run /path/to/run --name run_multi --model results/models/multi
    .venv/bin/python scripts/study_finetune.py --run /path/to/run --name smooth_dragon \\
        --model results/models/specific_dragon --eval dragon --iterations 3 --filter 1 0.7 0

Settings not given here are the run's ``config.yaml`` (schema defaults filled in): the fine-tuning
rate, epochs, batch size, the pose samples; the iterations are fixed (``--iterations``, default 3)
since a new model has no closed loop.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
import yaml
from snakemake.utils import validate

from sixdof.objects import read_objects_sheet
from sixdof.plan import HAND_BANK, dataset_name, tracker_settings
from sixdof.tables import read_scores, render_table3, table3
from sixdof.trackers.filters import AlphaBetaFilter
from sixdof.tracking import run_track_job
from sixdof.training import train_model

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", required=True, help="a finished default run's directory")
    ap.add_argument("--name", required=True, help="study name: results under --out/<name>")
    ap.add_argument("--objects", nargs="*", default=[], help="objects whose pair stores to fine-tune on")
    ap.add_argument("--model", help="a trained model folder (relative to --run) to score instead of fine-tuning")
    ap.add_argument("--eval", nargs="+", default=None, help="objects to score (default: the run's benchmark)")
    ap.add_argument("--pairs", type=int, default=None, help="pairs an epoch (default: the run's cap)")
    ap.add_argument("--hands", type=float, default=None, help="fine-tuning hands probability (default: the run's)")
    ap.add_argument("--occluder", type=float, default=0.0, help="fine-tuning occluder probability")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--pose-samples", type=float, nargs=3, metavar=("K", "MM", "DEG"), default=None)
    ap.add_argument("--depth-check", type=float, default=None, metavar="MM",
                    help="check each step against the observed depth, truncated at MM (evaluate.depth_check; 0: off); "
                         "default: the run's")
    ap.add_argument("--filter", type=float, nargs=3, metavar=("ALPHA_T", "ALPHA_R", "BETA"), default=None,
                    help="run the tracker behind an alpha-beta filter (sixdof.trackers.filters; docs/tracking.md)")
    ap.add_argument("--only", default="", help="score only the sequences whose name starts with this")
    ap.add_argument("--out", default="results/studies/finetune")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    run = Path(a.run).resolve()
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    validate(cfg, str(ROOT / "src/sixdof/schemas/config.schema.yaml"))
    t, s, ev = cfg["train"], cfg["synth"], cfg["evaluate"]
    objects = a.eval or cfg["objects"]["benchmark"]
    out = Path(a.out) / a.name
    out.mkdir(parents=True, exist_ok=True)
    if a.model:
        model = run / a.model
    else:
        if not a.objects:
            ap.error("give --objects to fine-tune on, or --model")
        model = out / "model"
        stores = [str(run / "results/synth" / f"{dataset_name(o, s['sampler'], s['dt_mm'], s['dr_deg'])}.zarr")
                  for o in a.objects]
        p_hands = t["finetune_hands"]["probability"] if a.hands is None else a.hands
        hands = {"bank": str(run / HAND_BANK), "probability": p_hands,
                 "palm_mm": list(t["finetune_hands"]["palm_mm"])} if p_hands > 0 else None
        occluder = {"probability": a.occluder, "max_fraction": t["finetune_occluder"]["max_fraction"]} \
            if a.occluder > 0 else None
        t0 = time.perf_counter()
        summary = train_model(stores, model, {"architecture": t["architecture"], "width": t["width"]}, t["epochs"],
                              batch_size=t["batch_size"], lr=t["finetune_lr"], weight_decay=t["weight_decay"],
                              val_fraction=t["val_fraction"], seed=a.seed,
                              max_pairs_per_epoch=a.pairs or t["max_pairs_per_epoch"], device="cpu",
                              lr_schedule=t["lr_schedule"], init_model=ROOT / t["pretrained"], occluder=occluder,
                              hands=hands)
        corr = ", ".join(f"{k} {v:.2f}" for k, v in summary["val_correlation"].items())
        print(f"trained in {time.perf_counter() - t0:.0f} s: validation loss {summary['best_val_loss']:.4f}; {corr}")
    ps = ev["pose_samples"] if a.pose_samples is None else \
        {"count": int(a.pose_samples[0]), "mm": a.pose_samples[1], "deg": a.pose_samples[2]}
    dc = ev["depth_check"] if a.depth_check is None else {"enabled": a.depth_check > 0, "truncation_mm": a.depth_check or 20.0}
    settings = {**tracker_settings({"kind": "deep", "table": "table3"}, ev), "iterations": a.iterations, "device": "cpu", "pose_samples": ps,
                "depth_check": dc}
    sheet = read_objects_sheet(run / cfg["objects_sheet"])
    scores = []
    for o in objects:
        seqs = sorted((run / "results/sequences" / o).glob(f"{a.only}*.zarr"))
        if not seqs:
            ap.error(f"{run / 'results/sequences' / o}: no packaged sequence {a.only}*.zarr of {o} in this run")
        preds = [out / "predictions" / o / f"{p.stem}.parquet" for p in seqs]
        preds[0].parent.mkdir(parents=True, exist_ok=True)
        scores.append(out / f"scores_{o}.parquet")
        run_track_job({"kind": "deep", "name": a.name}, o, [str(p) for p in seqs], [str(p) for p in preds],
                      run / sheet.loc[o, "mesh_path"], run / f"results/objects/{o}/model_info.json", settings,
                      model_dirs=[str(model)], threads=a.threads, scores_out=str(scores[-1]),
                      wrap=(lambda tr: AlphaBetaFilter(tr, *a.filter)) if a.filter else None)
    rows = read_scores(scores + [run / f"results/scores/static/{o}.parquet" for o in objects])
    t3 = table3(rows)
    t3.to_csv(out / "table3.csv", index=False)
    print(render_table3(t3)["md"])


if __name__ == "__main__":
    main()
