"""Ground-truth object poses for every Kinect colour frame of a sequence, by the paper's chain

.. math:: T_{obj}^{knt} = (T_{knt}^{kntm})^{-1}\\, (T_{kntm}^{vcn})^{-1}\\, T_{objm}^{vcn}\\, T_{obj}^{objm}

with the Vicon segments interpolated (SLERP + linear) at the synchronised time
``t_kinect + delta``. A frame whose object or Kinect markers were not tracked around that time
(a gap longer than ``max_gap_s``) is flagged invalid, never invented.

Table layout (one row per colour frame): ``frame``, ``t_kinect_s``, ``valid`` and ``T00 .. T33``
(row-major ``T_obj_to_knt``, metres, OpenCV camera frame). The table's file metadata (key
:data:`FIT_KEY`) holds the local fit of the object's Vicon trajectory that made it
(:func:`read_fit`), so that the packaging takes the poses at the depth frames from the same fit
without choosing it again.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from . import atomic, kinect

POSE_COLUMNS = [f"T{i}{j}" for i in range(4) for j in range(4)]
FIT_KEY = b"sixdof:vicon_fit"


def poses_table(t_kinect_s, poses, valid) -> pd.DataFrame:
    df = pd.DataFrame(np.asarray(poses).reshape(len(poses), 16), columns=POSE_COLUMNS)
    df.insert(0, "valid", np.asarray(valid, dtype=bool))
    df.insert(0, "t_kinect_s", np.asarray(t_kinect_s, dtype=np.float64))
    df.insert(0, "frame", np.arange(len(poses)))
    return df


def read_poses(path):
    """``(frames, t_kinect_s, poses (N, 4, 4), valid)`` from a ground-truth table."""
    df = pd.read_parquet(path)
    missing = [c for c in ["frame", "t_kinect_s", "valid"] + POSE_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: not a pose table (missing columns {missing[:4]})")
    return (df["frame"].to_numpy(), df["t_kinect_s"].to_numpy(), df[POSE_COLUMNS].to_numpy().reshape(-1, 4, 4),
            df["valid"].to_numpy(bool))


def write_table(df: pd.DataFrame, path, fit: dict | None = None) -> None:
    """Write a pose table (:func:`poses_table`) to ``path`` (Parquet, atomically); ``fit``: the
    local fit of one Vicon subject that made it, ``{"subject": name, "translation": (half-window
    s, degree), "rotation": (half-window s, degree)}``, kept in the file's metadata
    (:func:`read_fit`; floats written by ``repr``, so read back to the bit)."""
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    if fit is not None:
        value = {"subject": str(fit["subject"]),
                 **{k: [float(fit[k][0]), int(fit[k][1])] for k in ("translation", "rotation")}}
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), FIT_KEY: json.dumps(value).encode()})
    with atomic.atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def read_fit(path) -> dict | None:
    """The Vicon fit kept in a ground-truth table's metadata by :func:`write_table`:
    ``{"subject": name, "translation": (s, degree), "rotation": (s, degree)}``; None where the
    table holds none (a table written elsewhere). A value that is not such a fit is a
    ``ValueError`` naming the file."""
    import json

    import pyarrow.parquet as pq

    raw = (pq.read_schema(path).metadata or {}).get(FIT_KEY)
    if raw is None:
        return None
    try:
        d = json.loads(raw)
        fit = {"subject": str(d["subject"])}
        for k in ("translation", "rotation"):
            h, o = d[k]
            if not (isinstance(h, (int, float)) and np.isfinite(h) and h >= 0 and isinstance(o, int) and o >= 0):
                raise ValueError(f"{k}: {d[k]!r}")
            fit[k] = (float(h), int(o))
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{path}: metadata {FIT_KEY.decode()!r} is not a Vicon fit "
                         f"({{subject, translation: [s, degree], rotation: [s, degree]}}): {e}") from None
    return fit


def smoothing_candidates_s(candidates_ms) -> list:
    """``[(half-window s, degree), ...]`` of ``calibration.gt_smooth_candidates`` (``[[ms,
    degree], ...]``), for :class:`sixdof.capture.Chain`."""
    from .geometry import ms_to_s

    return [(float(ms_to_s(ms)), int(order)) for ms, order in (candidates_ms or [])]


def ground_truth(session_dir, kinect_json, sync_json, objcal_json, out_path, max_gap_frames: int = 2,
                 smooth_ms: float = 0.0, smooth_order: int = 2, smooth_candidates_ms=None) -> dict:
    """The ground-truth table of one sequence (module docstring); ``smooth_ms``, ``smooth_order``:
    half-window and degree of the local fit of the object's Vicon trajectory
    (:func:`sixdof.vicon.segment_at`); ``smooth_candidates_ms`` (``[[ms, degree], ...]``, None or
    empty: that fixed fit): the fit chosen among these by cross-validation on the object's Vicon
    samples, apart for translation and rotation (:meth:`sixdof.capture.Chain.smoothing`). The
    table keeps the fit used (:func:`read_fit`); so does the summary returned (half-window ms,
    degree)."""
    from .capture import Chain
    from .formats import read_json
    from .geometry import ms_to_s, s_to_ms

    ch = Chain(session_dir, kinect_json, sync_json, smooth_s=ms_to_s(smooth_ms), smooth_order=smooth_order,
               smooth_candidates=smoothing_candidates_s(smooth_candidates_ms))
    obj = ch.info["object"]
    T_obj_to_objm = np.array(read_json(objcal_json)["T_obj_to_objm"])
    t = kinect.open_recording(session_dir).times_s["color"]  # the recording's own tick length
    T_objm_knt, valid = ch.body_to_knt(obj, t, max_gap_s=max_gap_frames / ch.log.rate_hz)
    poses = np.full((len(t), 4, 4), np.nan)
    poses[valid] = T_objm_knt[valid] @ T_obj_to_objm
    fit = ch.smoothing(obj)
    write_table(poses_table(t, poses, valid), out_path, {"subject": obj, **fit})
    return {"frames": int(len(t)), "valid": int(valid.sum()),
            "fit_ms_degree": {k: [round(float(s_to_ms(fit[k][0])), 3), int(fit[k][1])] for k in ("translation", "rotation")}}


def ground_truth_job(session_dirs, kinect_json, sync_json, objcal_json, out_paths, max_gap_frames: int = 2,
                     smooth_ms: float = 0.0, smooth_order: int = 2, smooth_candidates_ms=None, log=None) -> list:
    """The Snakemake job of one object's sequences: :func:`ground_truth` for each,
    ``out_paths[k]`` the table of ``session_dirs[k]`` (each written atomically), in one process
    instead of one per sequence. Returns the per-sequence summaries."""
    if len(session_dirs) != len(out_paths):
        raise ValueError(f"{len(session_dirs)} sequences but {len(out_paths)} ground-truth outputs")
    out = []
    for d, path in zip(session_dirs, out_paths):
        out.append(ground_truth(d, kinect_json, sync_json, objcal_json, path, max_gap_frames, smooth_ms=smooth_ms,
                                smooth_order=smooth_order, smooth_candidates_ms=smooth_candidates_ms))
        if log is not None:
            log.info("%s: %s", d, out[-1])
    return out
