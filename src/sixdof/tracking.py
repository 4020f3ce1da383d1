"""The tracking stage's jobs: build the tracker of a plan entry (:func:`sixdof.plan.tracker_plan`)
and run it on its sequences under the paper's protocols (:mod:`sixdof.protocols`), writing one
prediction file per sequence (:mod:`sixdof.predictions`); import predictions made elsewhere. Each
job also scores what it wrote against the same stores (:func:`sixdof.tables.write_scores`): one
score file per tracker and object, so that the tables depend on a few files, not on every
prediction and store again. Trackers are in :mod:`sixdof.trackers`."""
from __future__ import annotations

import numpy as np

from .formats import read_json
from .geometry import mm_to_m, s_to_ms
from .predictions import import_release_predictions, write_predictions
from .protocols import protocol_for, run_protocol, sequence_frames
from .scenarios import parse_sequence
from .sequences import open_sequence
from .tables import write_scores
from .trackers.base import BUILTIN, Tracker, load_tracker


def make_tracker(entry: dict, obj: str, mesh_path, width_m: float, eval_cfg: dict, model_dir=None) -> Tracker:
    """The tracker of one :func:`sixdof.plan.tracker_plan` entry for object ``obj``; ``model_dir``:
    its trained model (a deep model, or the Tan et al. forest), made by a training rule."""
    kind = entry["kind"]
    if kind == "deep":
        from .trackers.render_compare import DeepTracker
        from .training import select_device

        ps, dc = eval_cfg["pose_samples"], eval_cfg.get("depth_check", {})
        return DeepTracker(model_dir, mesh_path, width_m, iterations=eval_cfg["iterations"],
                           device=select_device(eval_cfg["device"]), name=entry["name"], pose_samples=ps["count"],
                           sample_mm=ps["mm"], sample_deg=ps["deg"],
                           depth_check_mm=dc["truncation_mm"] if dc.get("enabled") else None)
    if kind == "icp":
        from .trackers.render_compare import ICPTracker

        c = eval_cfg["icp"]
        return ICPTracker(mesh_path, width_m, crop_px=c["crop_px"], max_dist_m=mm_to_m(c["max_dist_mm"]),
                          n_iter=c["n_iter"])
    if kind == "tan2015":
        from .trackers.tan2015 import RandomForestTracker

        return RandomForestTracker(model_dir, mesh_path, width_m, iterations=eval_cfg["tan2015"]["iterations"])
    if kind in BUILTIN:
        return BUILTIN[kind]()
    if kind == "custom":
        return load_tracker(entry["cls"], **entry["kwargs"])
    raise ValueError(f"tracker {entry.get('name')!r}: kind {kind!r} does not run here")


def track_sequences(tracker: Tracker, stores, out_paths, eval_cfg: dict, log=None) -> list:
    """Run ``tracker`` on each sequence store under the paper's protocol of its scenario
    (:func:`protocol_for`), against the store's ground truth, and write one prediction file per
    store (:func:`write_predictions`). Returns per-sequence summaries (frames, ms per frame,
    failures, and the tracker's own counters on the sequence, :meth:`Tracker.stats`, which the
    prediction file's metadata also holds)."""
    f = eval_cfg["failure"]
    summaries = []
    for store, out in zip(stores, out_paths):
        before = tracker.stats()
        seq = open_sequence(store)
        sp = parse_sequence(seq.name)
        protocol = protocol_for(sp["scenario"], sp["params"])
        res = run_protocol(tracker, sequence_frames(seq, tracker.uses_images), seq.poses, seq.valid, protocol,
                           reset_every=eval_cfg["reset_every"], fail_t_m=mm_to_m(f["t_mm"]),
                           fail_r_deg=f["r_deg"], fail_frames=f["frames"])
        counts = {k: v - before.get(k, 0) for k, v in tracker.stats().items()}
        meta = {**tracker.metadata(), "protocol": protocol, "object": seq.object, "sequence": seq.name}
        if counts:
            meta["stats"] = counts
        write_predictions(out, res, seq.timestamps, meta)
        tracked = ~res["reset"] & np.isfinite(res["pose"][:, 0, 0])
        ms = float(s_to_ms(np.median(res["time_s"][tracked]))) if tracked.any() else float("nan")
        summaries.append({"sequence": seq.name, "protocol": protocol, "frames": len(seq), "ms_per_frame": ms,
                          "failures": int(res["failure"].sum()), "stats": counts})
        if log is not None:
            log.info("%s/%s: %s, %d frames, %.1f ms per frame, %d failures%s", seq.object, seq.name, protocol,
                     len(seq), ms, summaries[-1]["failures"],
                     "".join(f", {k} {v}" for k, v in counts.items()))
    return summaries


def run_track_job(entry: dict, obj: str, stores, out_paths, mesh_path, info_json, eval_cfg: dict,
                  model_dirs=(), iterations_files=(), threads: int = 1, scores_out=None, log=None, wrap=None) -> list:
    """The ``track`` job: build the tracker of ``entry`` for ``obj`` and run it on its sequences;
    with ``scores_out``, score the predictions (:func:`sixdof.tables.write_scores`, tracker name
    ``entry["name"]``). A deep tracker with ``iterations: auto`` takes its iterations from its
    closed-loop file (:func:`sixdof.closed_loop.read_iterations`, rule closed_loop). ``wrap``
    (studies only, e.g. :class:`sixdof.trackers.filters.AlphaBetaFilter`): a function of the
    tracker returning the tracker to run."""
    if entry["kind"] in ("deep", "custom"):  # torch takes 3 s to import: only where a tracker may use it
        import torch

        torch.set_num_threads(threads)
    width_m = read_json(info_json)["width_m"]
    if entry["kind"] == "deep" and eval_cfg.get("iterations") == "auto":
        from .closed_loop import read_iterations

        if len(iterations_files) != 1:
            raise ValueError(f"tracker {entry['name']!r}: iterations: auto needs its closed-loop file (rule closed_loop)")
        eval_cfg = {**eval_cfg, "iterations": read_iterations(iterations_files[0])}
        if log is not None:
            log.info("%s: %d iterations per frame (%s)", entry["name"], eval_cfg["iterations"], iterations_files[0])
    tracker = make_tracker(entry, obj, mesh_path, width_m, eval_cfg, model_dir=model_dirs[0] if model_dirs else None)
    if wrap is not None:
        tracker = wrap(tracker)
    summaries = track_sequences(tracker, stores, out_paths, eval_cfg, log=log)
    if scores_out is not None:
        _score(entry, out_paths, stores, scores_out, log)
    return summaries


def _score(entry: dict, pred_paths, stores, scores_out, log) -> None:
    rows = write_scores(entry["name"], pred_paths, stores, scores_out)
    if log is not None:
        log.info("%s: %d per-frame score rows from %d sequences", scores_out, len(rows), len(pred_paths))


def run_import_job(entry: dict, stores, csv_paths, out_paths, eval_cfg: dict, scores_out=None, log=None) -> None:
    """The ``import_predictions`` job: release ``prediction_pose.csv`` files -> prediction files,
    scored into ``scores_out`` as :func:`run_track_job` does."""
    for store, csv_path, out in zip(stores, csv_paths, out_paths):
        seq = open_sequence(store)
        res = import_release_predictions(csv_path, seq, eval_cfg)
        meta = {"name": entry["name"], "class": "external", "source": str(csv_path), "object": seq.object,
                "sequence": seq.name}
        write_predictions(out, res, seq.timestamps, meta)
        if log is not None:
            log.info("%s: %d frames, %d resets, %d failures", csv_path, len(seq), int(res["reset"].sum()),
                     int(res["failure"].sum()))
    if scores_out is not None:
        _score(entry, out_paths, stores, scores_out, log)
