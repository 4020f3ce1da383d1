"""Synchronisation: the constant offset ``delta`` with ``t_vicon = t_kinect + delta``.

For a candidate ``delta`` the Vicon board and Kinect-marker poses are interpolated at
``t_kinect + delta``, the board corners are expressed in the Kinect marker frame, and one PnP over
all frames gives ``T_kntm_to_knt`` and the reprojection RMSE of the detected corners. While the
board moves, a wrong offset puts the Vicon corners where the board was at another time, so the
RMSE is smallest at the true offset. The search is coarse to fine: a grid over the search window,
then grids ten times finer around the best value, down to ``tol_s``. It then runs again without
the frames that are off as a whole at that offset (:func:`consistent_board_frames`).
"""
from __future__ import annotations

import numpy as np

from .calibration import CalibrationError, consistent_frames, solve_pnp
from .geometry import inverse, transform_points


def corners_in_kntm(log, t_vicon_s, T_pattern_to_brd, corners_pattern):
    """Board corners in the Kinect marker frame at Vicon times: ``(F, M, 3)`` and valid ``(F,)``."""
    T_k, ok_k = log.segment_at("Kinect", t_vicon_s, average_if_static=True)
    T_b, ok_b = log.segment_at("Board", t_vicon_s)
    ok = ok_k & ok_b
    X = np.full((len(t_vicon_s), len(corners_pattern), 3), np.nan)
    c_brd = transform_points(T_pattern_to_brd, corners_pattern)
    for f in np.nonzero(ok)[0]:
        X[f] = transform_points(inverse(T_k[f]) @ T_b[f], c_brd)
    return X, ok


def reprojection_at(delta_s, t_kinect_s, corners_px, log, T_pattern_to_brd, corners_pattern, intr, frames=None):
    """``(rmse_px, T_kntm_to_knt, n_frames)`` of the joint PnP at one offset, over the board
    frames with Vicon poses (and in ``frames``, (F,) bool, where given)."""
    X, ok = corners_in_kntm(log, t_kinect_s + delta_s, T_pattern_to_brd, corners_pattern)
    if frames is not None:
        ok = ok & np.asarray(frames, bool)
    if ok.sum() < 3:
        raise CalibrationError(f"only {ok.sum()} board frames have Vicon poses at offset {delta_s:.4f} s")
    T, rmse, _ = solve_pnp(X[ok].reshape(-1, 3), corners_px[ok].reshape(-1, 2), intr.K, intr.dist)
    return rmse, T, int(ok.sum())


def consistent_board_frames(delta_s, t_kinect_s, corners_px, log, T_pattern_to_brd, corners_pattern, intr,
                            k_mad: float = 5.0):
    """``(keep, posed, X)``: (F,) bool each, the board frames with Vicon poses at offset
    ``delta_s`` (``posed``) and those of them whose corners agree with the joint PnP over them all
    (:func:`sixdof.calibration.consistent_frames`); and the corners in the Kinect-marker frame at
    that offset (:func:`corners_in_kntm`), for a PnP over the frames kept."""
    X, ok = corners_in_kntm(log, t_kinect_s + delta_s, T_pattern_to_brd, corners_pattern)
    if ok.sum() < 3:
        raise CalibrationError(f"only {ok.sum()} board frames have Vicon poses at offset {delta_s:.4f} s")
    _, _, res = solve_pnp(X[ok].reshape(-1, 3), corners_px[ok].reshape(-1, 2), intr.K, intr.dist)
    out = np.zeros(len(ok), bool)
    out[np.nonzero(ok)[0]] = consistent_frames(res.reshape(int(ok.sum()), -1), k_mad)
    return out, ok, X


def find_offset(t_kinect_s, corners_px, log, T_pattern_to_brd, corners_pattern, intr,
                search_s: float = 0.5, coarse_step_s: float = 0.01, tol_s: float = 1e-5, robust: bool = True):
    """Coarse-to-fine search of ``delta`` in ``[-search_s, search_s]``. With ``robust``, the
    search runs again over the frames consistent at the first offset
    (:func:`consistent_board_frames`), when that leaves any out. Returns a dict with ``delta_s``,
    ``rmse_px``, the curve of every evaluated offset (of the last search), the final step and the
    ``rejected_frames`` (indices)."""
    res = _search_offset(t_kinect_s, corners_px, log, T_pattern_to_brd, corners_pattern, intr, search_s,
                         coarse_step_s, tol_s, None)
    res["rejected_frames"] = []
    if robust:
        keep, posed, _ = consistent_board_frames(res["delta_s"], t_kinect_s, corners_px, log, T_pattern_to_brd,
                                              corners_pattern, intr)
        rejected = np.nonzero(posed & ~keep)[0]
        if len(rejected):  # the frames without Vicon poses here may have them at another offset
            res = _search_offset(t_kinect_s, corners_px, log, T_pattern_to_brd, corners_pattern, intr, search_s,
                                 coarse_step_s, tol_s, ~(posed & ~keep))
            res["rejected_frames"] = [int(i) for i in rejected]
    return res


def _search_offset(t_kinect_s, corners_px, log, T_pattern_to_brd, corners_pattern, intr, search_s, coarse_step_s,
                   tol_s, frames):
    cache = {}

    def cost(d):
        key = round(d, 9)
        if key not in cache:
            try:
                cache[key] = reprojection_at(d, t_kinect_s, corners_px, log, T_pattern_to_brd, corners_pattern, intr,
                                             frames)[0]
            except CalibrationError:
                cache[key] = np.inf
        return cache[key]

    grid = np.arange(-search_s, search_s + 1e-12, coarse_step_s)
    best = grid[int(np.argmin([cost(d) for d in grid]))]
    step = coarse_step_s
    while step > tol_s:
        fine = best + np.arange(-10, 11) * (step / 10)
        best = fine[int(np.argmin([cost(d) for d in fine]))]
        step /= 10
    if not np.isfinite(cost(best)):
        raise CalibrationError("synchronisation failed: no offset gives a PnP solution")
    if abs(best) > search_s - coarse_step_s:
        raise CalibrationError(f"the best offset {best:.3f} s lies on the edge of the search window "
                               f"+-{search_s} s; widen sync.search_s")
    curve = sorted(cache.items())
    return {"delta_s": float(best), "rmse_px": float(cost(best)), "final_step_s": float(step),
            "curve_s": [c[0] for c in curve], "curve_rmse_px": [float(c[1]) for c in curve]}
