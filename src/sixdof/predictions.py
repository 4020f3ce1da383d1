"""Prediction files: one parquet table per (tracker, sequence) in the layout of the ground-truth
tables, and the release's ``prediction_pose.csv`` both ways (import of predictions made
elsewhere, export of ours). A lost frame is a NaN pose (docs/tracking.md)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from . import atomic
from .exchange import ExchangeFormatError, read_pose_csv, write_pose_csv
from .geometry import is_pose, mm_to_m, opencv_to_opengl, opengl_to_opencv
from .ground_truth import poses_table, read_poses
from .metrics import rotation_error_rad, translation_error_m
from .protocols import count_failures


def import_release_predictions(csv_path, seq, eval_cfg: dict) -> dict:
    """A :func:`sixdof.protocols.run_protocol`-like result from a release ``prediction_pose.csv`` (row-major 4x4,
    metres, OpenGL camera frame, one row per frame of the sequence ``seq``; a NaN row is a lost
    frame, scored as such by :mod:`sixdof.metrics`). The frames that
    equal the ground truth to 1e-6 m and 1e-6 rad are the resets (the authors' evaluation drops
    them the same way); failures are counted by :func:`count_failures`; times are unknown (NaN)."""
    gl = read_pose_csv(csv_path)
    if len(gl) != len(seq):
        raise ExchangeFormatError(f"{csv_path}: {len(gl)} poses for a sequence of {len(seq)} frames ({seq.path})")
    finite = np.isfinite(gl).all(axis=(1, 2))  # the others are lost frames (read_pose_csv)
    bad = finite.any() and not is_pose(gl[finite], atol=1e-4)  # batched; rows walked only to name one
    for i in (np.nonzero(finite)[0] if bad else []):
        if not is_pose(gl[i], atol=1e-4):
            raise ExchangeFormatError(f"{csv_path}: pose of frame {i} (data row {i + 1}) is not a rigid transform "
                                      f"(row-major 4x4, metres, expected)")
    pose = np.full_like(gl, np.nan)
    pose[finite] = opengl_to_opencv(gl[finite])
    ok = finite & seq.valid
    reset = np.zeros(len(seq), bool)
    reset[ok] = (translation_error_m(pose[ok], seq.poses[ok]) < 1e-6) & \
                (rotation_error_rad(pose[ok], seq.poses[ok]) < 1e-6)
    f = eval_cfg["failure"]
    failure = count_failures(pose, seq.poses, seq.valid, reset, mm_to_m(f["t_mm"]), f["r_deg"], f["frames"])
    return {"pose": pose, "reset": reset, "failure": failure, "time_s": np.full(len(seq), np.nan)}


def write_predictions(path, result: dict, timestamps_s, metadata: dict) -> None:
    """One sequence's predictions (:func:`run_protocol` result) as a parquet table in the layout
    of the ground-truth tables (:func:`sixdof.ground_truth.poses_table`: ``frame``, ``t_kinect_s``,
    ``valid`` = a prediction exists, ``T00..T33``) plus ``reset``, ``failure``, ``time_s``; the
    tracker's ``metadata`` goes in the file's key-value metadata. Written atomically."""
    pose = np.asarray(result["pose"], dtype=np.float64)
    df = poses_table(timestamps_s, pose, np.isfinite(pose[:, 0, 0]))
    for k in ("reset", "failure", "time_s"):
        df[k] = np.asarray(result[k])
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"sixdof_tracker": json.dumps(metadata).encode()})
    with atomic.atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def read_predictions(path):
    """``(result dict as from run_protocol, metadata)`` of a prediction file; ``ValueError`` naming
    the file when it is not one."""
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises several types for a missing or broken file
        raise ValueError(f"{path}: not a readable prediction file ({type(exc).__name__}: {exc})") from None
    missing = [c for c in ("reset", "failure", "time_s") if c not in table.column_names]
    if missing:
        raise ValueError(f"{path}: not a prediction file (missing columns {missing})")
    _, _, pose, _ = read_poses(path)
    df = table.to_pandas()
    meta = json.loads((table.schema.metadata or {}).get(b"sixdof_tracker", b"{}"))
    return {"pose": pose, "reset": df["reset"].to_numpy(bool), "failure": df["failure"].to_numpy(bool),
            "time_s": df["time_s"].to_numpy(np.float64)}, meta


def export_release_predictions(pred_paths, out_dir) -> None:
    """Prediction files -> ``out_dir/<object>_<sequence>/prediction_pose.csv`` (the release's
    evaluation input: row-major 4x4, metres, OpenGL camera frame). Frames without a prediction
    (before the first valid ground truth) are written as NaN rows. Written atomically."""
    with atomic.atomic_path(out_dir) as tmp:
        Path(tmp).mkdir(parents=True)
        for p in pred_paths:
            res, meta = read_predictions(p)
            pose = res["pose"]
            gl = np.full_like(pose, np.nan)
            ok = np.isfinite(pose[:, 0, 0])
            gl[ok] = opencv_to_opengl(pose[ok])
            d = Path(tmp) / f"{meta['object']}_{meta['sequence']}"
            d.mkdir()
            write_pose_csv(d / "prediction_pose.csv", gl)
