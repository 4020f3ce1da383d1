"""Pose errors (after bop_toolkit's ``pose_error.py``), all batched over leading axes.

Translation error (metres):

.. math:: e_t = \\lVert t_1 - t_2 \\rVert_2

Rotation error, the geodesic angle on SO(3) (radians):

.. math:: e_R = \\arccos\\left(\\frac{\\mathrm{tr}(R_1^T R_2) - 1}{2}\\right)

``arccos`` is ill-conditioned near 0 and pi (its derivative diverges, so rounding in the trace
becomes a large angle error, and round-off can push the argument outside [-1, 1]). We evaluate the
same angle as

.. math:: e_R = \\operatorname{atan2}\\left(\\tfrac12 \\lVert \\mathrm{vee}(M - M^T) \\rVert,\\;
          \\tfrac12 (\\mathrm{tr} M - 1)\\right), \\quad M = R_1^T R_2,

(sin and cos of the same angle), which is accurate to round-off over all of [0, pi] and never NaN.
"""
from __future__ import annotations

import numpy as np

from .geometry import m_to_mm, rotation_of, translation_of


def translation_error_m(T1, T2) -> np.ndarray:
    """L2 distance between the translations of two poses, metres (batched)."""
    return np.linalg.norm(translation_of(T1) - translation_of(T2), axis=-1)


def rotation_angle_between(R1, R2) -> np.ndarray:
    """Geodesic angle (radians, in [0, pi]) between rotation matrices ``R1`` and ``R2`` (batched)."""
    R1 = np.asarray(R1, dtype=np.float64)
    R2 = np.asarray(R2, dtype=np.float64)
    M = np.swapaxes(R1, -1, -2) @ R2
    cos = 0.5 * (np.trace(M, axis1=-2, axis2=-1) - 1.0)
    skew = np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        axis=-1,
    )
    sin = 0.5 * np.linalg.norm(skew, axis=-1)
    return np.arctan2(sin, cos)


def rotation_error_rad(T1, T2) -> np.ndarray:
    """Geodesic rotation angle between two poses, radians (batched)."""
    return rotation_angle_between(rotation_of(T1), rotation_of(T2))


def rotation_error_deg(T1, T2) -> np.ndarray:
    """Geodesic rotation angle between two poses, degrees (batched)."""
    return np.rad2deg(rotation_error_rad(T1, T2))


def pose_errors(T_pred, T_gt):
    """``(translation error in mm, rotation error in degrees)`` as the paper's tables report them."""
    return m_to_mm(translation_error_m(T_pred, T_gt)), rotation_error_deg(T_pred, T_gt)


# -------------------------------------------------------------- the paper's per-frame measures
def lost_frames(pred, gt_valid) -> np.ndarray:
    """Frames a tracker reported lost: a NaN pose (docs/tracking.md, "Reporting a lost frame") at
    or after the first frame with a valid ground truth, where every protocol has started the
    tracker. A lost frame is never dropped: its error and jitter are +inf (worse than any
    threshold, so it raises the medians and counts toward a failure). NaN poses before that frame
    are frames the tracker was not started on, and are not scored."""
    P = np.asarray(pred, dtype=np.float64)
    v = np.asarray(gt_valid, bool)
    started = np.zeros(len(P), bool)
    if v.any():
        started[int(np.argmax(v)):] = True
    return started & ~np.isfinite(P.reshape(len(P), -1)).all(axis=1)


def jitter(poses, skip_until: int = 20, lost=None):
    """Stability (Garon et al. 2018, sec. 4.1): the change between consecutive predicted poses,
    :math:`\\delta_t(t_{i-1}, t_i)` (mm) and :math:`\\delta_R(R_{i-1}, R_i)` (degrees), for the frames
    ``i > skip_until`` (the authors' evaluation skips indices <= 20) whose two poses are known,
    and +inf where either of the two is ``lost`` (:func:`lost_frames`). Returns
    ``(frame indices, mm, deg)``."""
    P = np.asarray(poses, dtype=np.float64)
    lost = np.zeros(len(P), bool) if lost is None else np.asarray(lost, bool)
    known = np.isfinite(P.reshape(len(P), -1)).all(axis=1)
    i = np.arange(1, len(P))
    ok = (i > skip_until) & (known[1:] | lost[1:]) & (known[:-1] | lost[:-1])
    i = i[ok]
    mm, deg = np.full(len(i), np.inf), np.full(len(i), np.inf)
    k = known[i] & known[i - 1]
    mm[k] = m_to_mm(translation_error_m(P[i[k] - 1], P[i[k]]))
    deg[k] = rotation_error_deg(P[i[k] - 1], P[i[k]])
    return i, mm, deg


def tracking_errors(pred, gt, gt_valid, reset):
    """Occlusion and interaction (sec. 4.2, 4.3): per-frame errors against the ground truth, on the
    frames with a valid ground truth that are not resets (their error is zero by construction and
    the authors' evaluation drops them); a lost frame (:func:`lost_frames`) scores +inf. Returns
    ``(frame indices, mm, deg)``."""
    pred, gt = np.asarray(pred, dtype=np.float64), np.asarray(gt, dtype=np.float64)
    lost = lost_frames(pred, gt_valid)
    known = np.isfinite(pred.reshape(len(pred), -1)).all(axis=1)
    ok = np.asarray(gt_valid, bool) & ~np.asarray(reset, bool) & (known | lost)
    i = np.nonzero(ok)[0]
    mm, deg = np.full(len(i), np.inf), np.full(len(i), np.inf)
    k = known[i]
    mm[k] = m_to_mm(translation_error_m(pred[i[k]], gt[i[k]]))
    deg[k] = rotation_error_deg(pred[i[k]], gt[i[k]])
    return i, mm, deg


def ground_truth_speed(gt, gt_valid):
    """Inter-frame displacement of the ground truth (sec. 4.3): per frame i,
    :math:`\\delta_t(t^*_{i-1}, t^*_i)` in mm/frame and :math:`\\delta_R(R^*_{i-1}, R^*_i)` in
    degrees/frame; NaN where frame i or i - 1 has no valid ground truth (and at frame 0)."""
    gt = np.asarray(gt, dtype=np.float64)
    v = np.asarray(gt_valid, bool)
    mm, deg = np.full(len(gt), np.nan), np.full(len(gt), np.nan)
    ok = np.zeros(len(gt), bool)
    ok[1:] = v[1:] & v[:-1]
    i = np.nonzero(ok)[0]
    mm[i] = m_to_mm(translation_error_m(gt[i - 1], gt[i]))
    deg[i] = rotation_error_deg(gt[i - 1], gt[i])
    return mm, deg


def binned_medians(values, keys, edges):
    """Median of ``values`` in each bin ``(edges[k], edges[k + 1]]`` of ``keys`` (NaN when a bin is
    empty), and the count per bin."""
    values, keys = np.asarray(values, dtype=np.float64), np.asarray(keys, dtype=np.float64)
    med, count = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (keys > lo) & (keys <= hi) & ~np.isnan(values)  # a lost frame (+inf) counts
        med.append(float(np.median(values[sel])) if sel.any() else float("nan"))
        count.append(int(sel.sum()))
    return np.array(med), np.array(count)
