"""Calibration estimators of the capture rig (pure functions; the stages in
:mod:`sixdof.capture` feed them from the raw logs).

- pivot calibration: a sphere fitted to the probe-marker positions gives the probe tip;
- board geometry: the pivot-calibrated corners fix the printed pattern in the board marker frame;
- Kinect calibration: PnP of detected corners against Vicon corners gives ``T_kntm_to_knt``;
- depth correction: a linear map of measured depth fitted on a planar target of known pose;
- object calibration: point-to-plane ICP of the mesh against Kinect depth gives ``T_obj_to_objm``.
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial import cKDTree

from .geometry import fit_rigid, inverse, m_to_mm, make_pose, pose_from_rotvec, rotvec_of, transform_points


class CalibrationError(ValueError):
    """An estimator that cannot work on its input; the message says what is missing."""


# ------------------------------------------------------------------------------ sphere fit
def fit_sphere_algebraic(points):
    """Linear least-squares sphere: :math:`|p|^2 = 2 c \\cdot p + k`, :math:`k = r^2 - |c|^2`.

    Solves ``[2p, 1] [c; k] = |p|^2`` and returns ``(centre, radius)``. Raises
    :class:`CalibrationError` when the points do not span a sphere (too few, or coplanar)."""
    p = np.asarray(points, dtype=np.float64)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < 10:
        raise CalibrationError(f"sphere fit needs at least 10 points, got {len(p)}")
    mu = p.mean(axis=0)
    q = p - mu  # centred for conditioning
    sv = np.linalg.svd(q, compute_uv=False)
    if sv[-1] < 1e-3 * sv[0]:
        raise CalibrationError("degenerate pivot motion: the marker positions are (nearly) coplanar or "
                               "collinear, so the pivot point is not determined")
    A = np.column_stack([2 * q, np.ones(len(q))])
    b = np.sum(q * q, axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:3]
    r2 = sol[3] + c @ c
    if r2 <= 0:
        raise CalibrationError("sphere fit failed (negative squared radius)")
    return c + mu, float(np.sqrt(r2))


def fit_sphere(points, n_iter: int = 20, reject_sigma: float = 3.0):
    """Algebraic fit, then Gauss-Newton on the geometric residuals :math:`e_i = |p_i - c| - r`
    with outlier rejection (residuals beyond ``reject_sigma`` robust sigmas, from the MAD).

    Returns a dict: ``centre``, ``radius``, ``rms`` (of inliers), ``n_inliers``, ``n_points``."""
    p = np.asarray(points, dtype=np.float64)
    p = p[np.all(np.isfinite(p), axis=1)]
    c, r = fit_sphere_algebraic(p)
    keep = np.ones(len(p), bool)
    for _ in range(n_iter):
        d = p[keep] - c
        dist = np.linalg.norm(d, axis=1)
        e = dist - r
        J = np.column_stack([-d / dist[:, None], -np.ones(len(d))])
        step, *_ = np.linalg.lstsq(J, -e, rcond=None)
        c, r = c + step[:3], r + step[3]
        res = np.linalg.norm(p - c, axis=1) - r
        sigma = 1.4826 * np.median(np.abs(res - np.median(res))) + 1e-9
        new_keep = np.abs(res) < reject_sigma * sigma
        if np.linalg.norm(step) < 1e-10 and np.array_equal(new_keep, keep):
            break
        keep = new_keep
        if keep.sum() < 10:
            raise CalibrationError("sphere fit: too few inliers after outlier rejection")
    res = np.linalg.norm(p[keep] - c, axis=1) - r
    return {"centre": c, "radius": float(r), "rms": float(np.sqrt(np.mean(res ** 2))),
            "n_inliers": int(keep.sum()), "n_points": int(len(p))}


def board_from_corners(corners_pattern, corners_brd):
    """``T_pattern_to_brd`` from a few pivot-calibrated corners: a rigid fit of their known
    positions on the printed pattern (metres) to their measured positions in the board marker
    frame. Needs three non-collinear corners. Returns ``(T, rms_m)``."""
    a = np.asarray(corners_pattern, dtype=np.float64)
    b = np.asarray(corners_brd, dtype=np.float64)
    if len(a) < 3:
        raise CalibrationError(f"the board needs at least 3 pivot-calibrated corners, got {len(a)}")
    sv = np.linalg.svd(a - a.mean(axis=0), compute_uv=False)
    if sv[1] < 1e-6:
        raise CalibrationError("the pivot-calibrated corners are collinear")
    T = fit_rigid(a, b)
    rms = float(np.sqrt(np.mean(np.sum((transform_points(T, a) - b) ** 2, axis=1))))
    return T, rms


# ---------------------------------------------------------------------------------- PnP
def solve_pnp(points_3d, points_2d, K, dist=None):
    """Camera pose ``T_world_to_cam`` from 3D-2D correspondences (world = the frame of
    ``points_3d``): SQPnP for the start, then Levenberg-Marquardt on the reprojection error.
    Returns ``(T, rmse_px, residuals_px)``."""
    X = np.ascontiguousarray(np.asarray(points_3d, dtype=np.float64).reshape(-1, 1, 3))
    x = np.ascontiguousarray(np.asarray(points_2d, dtype=np.float64).reshape(-1, 1, 2))
    if len(X) < 6:
        raise CalibrationError(f"PnP needs at least 6 correspondences, got {len(X)}")
    d = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(X, x, K, d, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        raise CalibrationError("PnP failed")
    rvec, tvec = cv2.solvePnPRefineLM(X, x, K, d, rvec, tvec,
                                      (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-12))
    proj, _ = cv2.projectPoints(X, rvec, tvec, K, d)
    res = np.linalg.norm(proj.reshape(-1, 2) - x.reshape(-1, 2), axis=1)
    return pose_from_rotvec(rvec.ravel(), tvec.ravel()), float(np.sqrt(np.mean(res ** 2))), res


def consistent_frames(residuals_px, k_mad: float = 5.0, floor_px: float = 0.05) -> np.ndarray:
    r"""(F,) bool: the board frames whose corners agree with the joint PnP, from their per-corner
    reprojection residuals ``residuals_px`` (F, M). A frame's RMSE :math:`r_f = (\frac{1}{M}
    \sum_m e_{fm}^2)^{1/2}` is kept when :math:`r_f \le \max(\tilde r + k\,1.4826\,
    \mathrm{median}_f |r_f - \tilde r|,\ 2 \tilde r,\ r_0)` (:math:`\tilde r` the median over
    frames: a robust z-score of ``k_mad``; a frame within twice the typical RMSE, or within
    ``floor_px`` :math:`r_0`, well under any corner detector's noise, is never off, so noise-free
    or uniform residuals keep every frame). A frame off as a whole (frame RMSE 0.5-1.4 px where the median frame
    sits at 0.12 px, some corners up to 7 px off; the default rig's seed 1 had 10 of 120) would otherwise pull the pose: it took the
    Kinect calibration 1.01 mm off, against 0.20 mm with those frames left out of the
    synchronisation and the calibration (docs/capture.md)."""
    r = np.sqrt(np.mean(np.asarray(residuals_px, dtype=np.float64) ** 2, axis=1))
    med = np.median(r)
    return r <= max(med + k_mad * 1.4826 * np.median(np.abs(r - med)), 2.0 * med, floor_px)


def detect_checkerboard(rgb, inner_corners):
    """Sub-pixel inner corners of a checkerboard, row-major (N, 2) in pixels, ordered from the
    pattern's first inner corner, or None when the board is not found.

    OpenCV's detector may return the grid rotated by 180 degrees. The printed pattern (one even
    and one odd count of squares) has a black square diagonally outside its first inner corner
    (sixdof.scene.checkerboard), so the order is flipped when that square is light."""
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    ok, c = cv2.findChessboardCornersSB(gray, tuple(inner_corners))
    if not ok:
        return None
    c = c.reshape(-1, 2).astype(np.float64)
    nc = inner_corners[0]
    c = cv2.cornerSubPix(gray, c.astype(np.float32).reshape(-1, 1, 2), (5, 5), (-1, -1),
                         (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 1e-3)).reshape(-1, 2).astype(np.float64)

    def outer_square_level(corners):
        p = corners[0] + 0.5 * (corners[0] - corners[1]) + 0.5 * (corners[0] - corners[nc])
        u, v = int(round(p[0])), int(round(p[1]))
        if not (0 <= v < gray.shape[0] and 0 <= u < gray.shape[1]):
            return np.nan
        return float(np.median(gray[max(0, v - 1):v + 2, max(0, u - 1):u + 2]))

    first, last = outer_square_level(c), outer_square_level(c[::-1])
    if np.isfinite(first) and np.isfinite(last) and first > last:
        c = c[::-1].copy()
    return c


# ------------------------------------------------------------------------ depth correction
def fit_depth_correction(z_measured_m, z_true_m, reject_sigma: float = 3.0, n_iter: int = 5):
    """Linear correction :math:`z = a z_m + b` (T-LESS style) by least squares with iterative
    outlier rejection. Returns ``{'scale': a, 'offset_m': b, 'rms_m': ..., 'n': ...}``."""
    zm = np.asarray(z_measured_m, dtype=np.float64).ravel()
    zt = np.asarray(z_true_m, dtype=np.float64).ravel()
    ok = np.isfinite(zm) & np.isfinite(zt) & (zm > 0) & (zt > 0)
    zm, zt = zm[ok], zt[ok]
    if len(zm) < 100 or np.ptp(zt) < 0.2:
        raise CalibrationError(f"depth correction needs target pixels over a range of distances "
                               f"(got {len(zm)} pixels spanning {np.ptp(zt) if len(zt) else 0:.2f} m)")
    keep = np.ones(len(zm), bool)
    for _ in range(n_iter):
        A = np.column_stack([zm[keep], np.ones(keep.sum())])
        (a, b), *_ = np.linalg.lstsq(A, zt[keep], rcond=None)
        res = a * zm + b - zt
        sigma = 1.4826 * np.median(np.abs(res[keep])) + 1e-9
        keep = np.abs(res) < reject_sigma * sigma
    res = a * zm[keep] + b - zt[keep]
    return {"scale": float(a), "offset_m": float(b), "rms_m": float(np.sqrt(np.mean(res ** 2))), "n": int(keep.sum())}


def apply_depth_correction(depth_m, correction: dict) -> np.ndarray:
    """:math:`z = a z_m + b` where ``depth_m > 0``; missing pixels stay 0."""
    d = np.asarray(depth_m, dtype=np.float32)
    return np.where(d > 0, correction["scale"] * d + correction["offset_m"], 0.0).astype(np.float32)


# ------------------------------------------------------------------------ point-to-plane ICP
def icp_point_to_plane(model_pts, model_nrm, views, T_init, max_dist_m=0.01, n_iter=40, min_points=200):
    """Refine a shared transform ``T`` (model frame -> marker frame) so that, in every view,
    ``T_marker_to_cam @ T @ model`` meets the observed points.

    ``views`` is a list of ``(T_marker_to_cam, observed points (N, 3) in the camera)``. Each
    iteration matches every observed point to its nearest transformed model point (rejecting
    pairs farther than ``max_dist_m``, shrinking to 3 robust sigmas) and solves the linearised
    point-to-plane problem :math:`\\min \\sum ((R q_i + t - \\hat p_i) \\cdot \\hat n_i)^2` for a
    small motion of ``T`` expressed in the marker frame. Returns ``(T, info)``."""
    T = np.asarray(T_init, dtype=np.float64).copy()
    P = np.asarray(model_pts, dtype=np.float64)
    N = np.asarray(model_nrm, dtype=np.float64)
    obs_m = []  # observed points in the marker frame, per view
    for T_m2c, q in views:
        obs_m.append(transform_points(inverse(T_m2c), np.asarray(q, dtype=np.float64)))
    Q = np.concatenate(obs_m)
    if len(Q) < min_points:
        raise CalibrationError(f"ICP: only {len(Q)} observed points on the object (need {min_points})")
    thr = max_dist_m
    info = {}
    for it in range(n_iter):
        Pm = transform_points(T, P)
        Nm = N @ T[:3, :3].T
        dist, idx = cKDTree(Pm).query(Q, distance_upper_bound=thr)
        ok = np.isfinite(dist)
        if ok.sum() < min_points:
            raise CalibrationError(f"ICP: {ok.sum()} matched points within {m_to_mm(thr):.1f} mm; "
                                   "the initial alignment is too far off")
        q, p, n = Q[ok], Pm[idx[ok]], Nm[idx[ok]]
        r = np.sum((p - q) * n, axis=1)  # signed point-to-plane distance of model to observation
        # small motion of the model in the marker frame: p' = p + w x p + v
        A = np.column_stack([np.cross(p, n), n])
        x, *_ = np.linalg.lstsq(A, -r, rcond=None)
        dT = pose_from_rotvec(x[:3], x[3:])
        T = dT @ T
        sigma = 1.4826 * np.median(np.abs(r)) + 1e-5
        thr = max(min(thr, 3 * sigma), 0.002)
        info = {"iterations": it + 1, "rms_m": float(np.sqrt(np.mean(r ** 2))), "n_matched": int(ok.sum()),
                "step_m": float(np.linalg.norm(x[3:])), "step_rad": float(np.linalg.norm(x[:3]))}
        if np.linalg.norm(x[3:]) < 1e-6 and np.linalg.norm(x[:3]) < 1e-6:
            break
    return T, info


def icp_candidates(model_pts, model_nrm, views, T_centroid, rotations, max_dist_m=0.02):
    """The paper's "rough axis alignment", automated: a short ICP from each candidate rotation
    (about the marker-centroid / vertex-centroid alignment ``T_centroid``). Returns the distinct
    converged solutions as ``[(score, T, info)]``, best first (score: matched points weighted by
    the inverse RMS). Shapes with near-symmetries give several close scores: the caller breaks
    the tie, e.g. with appearance (:func:`sixdof.capture.object_calibration`)."""
    found = []
    for R in rotations:
        T0 = T_centroid @ make_pose(R)
        try:
            T, info = icp_point_to_plane(model_pts, model_nrm, views, T0, max_dist_m=max_dist_m, n_iter=15)
        except CalibrationError:
            continue
        score = info["n_matched"] * (0.003 / max(info["rms_m"], 1e-4))
        found.append((score, T, info))
    if not found:
        raise CalibrationError("ICP did not converge from any initial orientation")
    found.sort(key=lambda x: -x[0])
    distinct = []
    for cand in found:
        if all(np.linalg.norm(cand[1][:3, 3] - d[1][:3, 3]) > 0.003
               or np.linalg.norm(rotvec_of(inverse(cand[1]) @ d[1])) > np.deg2rad(3) for d in distinct):
            distinct.append(cand)
    return distinct
