"""The paper's evaluation protocols, after Garon et al. 2018 and the authors' evaluation code.

- ``no_reset`` (stability): the tracker starts at the ground truth of the first frame and is
  never reset;
- ``reset`` (occlusion, interaction): reset to the ground truth every ``reset_every`` (15) frames;
- ``failures`` (interaction "free-hard"): a failure is an error over ``fail_t_m`` (3 cm) or
  ``fail_r_deg`` (20 degrees) on more than ``fail_frames`` (7) consecutive frames; the next
  frame is a reset to the ground truth, and failures are counted.

A reset happens only on a frame whose ground truth is valid (the next valid one otherwise); the
frame of a reset reports the ground-truth pose (the authors' evaluation drops those frames).
:func:`count_failures` applies the failure rule to predictions made elsewhere.
"""
from __future__ import annotations

import time

import numpy as np

from .metrics import lost_frames, rotation_error_deg, translation_error_m
from .trackers.base import Frame, Tracker

PROTOCOLS = ("no_reset", "reset", "failures")


def protocol_for(scenario: str, params: dict) -> str:
    """The paper's protocol of a sequence: stability -> ``no_reset``; occlusion and interaction
    -> ``reset``; the interaction "hard" (free-hard) sequences -> ``failures``."""
    if scenario == "stability":
        return "no_reset"
    if scenario == "interaction" and params.get("motion") == "hard":
        return "failures"
    return "reset"


def sequence_frames(seq, images: bool = True):
    """Frames of a packaged sequence (:func:`sixdof.sequences.open_sequence`), in order;
    ``images=False`` leaves ``rgb`` and ``depth_m`` as None (nothing decoded). Images are read a
    shard at a time (``frames_per_shard`` frames), a third of the cost of frame by frame."""
    n, block = len(seq), max(1, int(seq.attrs.get("frames_per_shard", 1)))
    for start in range(0, n, block):
        stop = min(n, start + block)
        rgb = seq.rgb(slice(start, stop)) if images else None
        depth = seq.depth_m(slice(start, stop)) if images else None
        for i in range(start, stop):
            yield Frame(i, rgb[i - start] if images else None, depth[i - start] if images else None,
                        seq.intrinsics, float(seq.timestamps[i]))


def run_protocol(tracker: Tracker, frames, gt_poses, gt_valid, protocol: str, reset_every: int = 15,
                 fail_t_m: float = 0.03, fail_r_deg: float = 20.0, fail_frames: int = 7) -> dict:
    """Run ``tracker`` over ``frames`` under ``protocol``; returns per-frame arrays:
    ``pose`` (N, 4, 4) predictions (NaN before the first valid ground truth), ``reset`` (bool),
    ``failure`` (bool, the frame a failure was declared), ``time_s`` (tracker time per frame)."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; choose one of {PROTOCOLS}")
    gt_poses = np.asarray(gt_poses, dtype=np.float64)
    gt_valid = np.asarray(gt_valid, dtype=bool)
    n = len(gt_poses)
    if tracker.uses_ground_truth:
        tracker.ground_truth = gt_poses
    pose = np.full((n, 4, 4), np.nan)
    reset = np.zeros(n, bool)
    failure = np.zeros(n, bool)
    time_s = np.zeros(n)
    started, due, since_reset, bad_run = False, True, 0, 0
    for frame in frames:
        i = frame.index
        if protocol == "reset" and since_reset >= reset_every:
            due = True
        if due and gt_valid[i]:
            t0 = time.perf_counter()
            tracker.reset(frame, gt_poses[i].copy())
            time_s[i] = time.perf_counter() - t0
            pose[i], reset[i] = gt_poses[i], True
            started, due, since_reset, bad_run = True, False, 1, 0
            continue
        if not started:
            continue
        t0 = time.perf_counter()
        p = np.asarray(tracker.track(frame), dtype=np.float64)
        time_s[i] = time.perf_counter() - t0
        if p.shape != (4, 4) or not np.isfinite(p).all():
            raise ValueError(f"tracker {tracker.name!r} returned an invalid pose at frame {i}: shape {p.shape}")
        pose[i] = p
        since_reset += 1
        if protocol == "failures" and gt_valid[i]:
            lost = (translation_error_m(p, gt_poses[i]) > fail_t_m) or (rotation_error_deg(p, gt_poses[i]) > fail_r_deg)
            bad_run = bad_run + 1 if lost else 0
            if bad_run > fail_frames:
                failure[i], due = True, True
    return {"pose": pose, "reset": reset, "failure": failure, "time_s": time_s}


def count_failures(pred, gt, gt_valid, reset, fail_t_m: float = 0.03, fail_r_deg: float = 20.0,
                   fail_frames: int = 7) -> np.ndarray:
    """The failure flags of predictions made elsewhere (:func:`sixdof.predictions.import_release_predictions`): a
    failure is declared on the frame that makes a run of lost frames (error over ``fail_t_m`` or
    ``fail_r_deg``, valid ground truth) longer than ``fail_frames``; a reset ends the run, as
    in :func:`run_protocol`, and so does a failure (the protocol's reset frame follows it, even
    where the file does not show it). A frame the tracker reported lost (a NaN pose,
    :func:`sixdof.metrics.lost_frames`) is a lost frame."""
    pred, gt = np.asarray(pred, np.float64), np.asarray(gt, np.float64)
    known = np.isfinite(pred.reshape(len(pred), -1)).all(axis=1)
    reported_lost = lost_frames(pred, gt_valid)
    scored = np.asarray(gt_valid, bool) & (known | reported_lost)
    lost = reported_lost.copy()
    k = scored & known
    lost[k] = (translation_error_m(pred[k], gt[k]) > fail_t_m) | (rotation_error_deg(pred[k], gt[k]) > fail_r_deg)
    failure = np.zeros(len(pred), bool)
    run = 0
    for i in range(len(pred)):  # the run length carries state: a short loop over booleans
        if reset[i]:
            run = 0
            continue
        if not scored[i]:
            continue
        run = run + 1 if lost[i] else 0
        if run == fail_frames + 1:
            failure[i] = True
            run = -1  # the protocol resets the next frame: a tracker still lost fails again 8 frames on
    return failure
