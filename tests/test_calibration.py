"""Calibration estimators against known answers."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sixdof import geometry as g
from sixdof.calibration import (
    CalibrationError,
    apply_depth_correction,
    board_from_corners,
    consistent_frames,
    fit_depth_correction,
    fit_sphere,
    fit_sphere_algebraic,
    icp_point_to_plane,
    solve_pnp,
)
from sixdof.camera import Intrinsics, project
from sixdof.sync import consistent_board_frames, find_offset, reprojection_at
from sixdof.vicon import ViconLog, segment_at


def cap_points(rng, centre, radius, n=400, noise=0.0002):
    theta = np.deg2rad(rng.uniform(10, 40, n))
    psi = rng.uniform(0, 2 * np.pi, n)
    u = np.column_stack([np.sin(theta) * np.cos(psi), np.sin(theta) * np.sin(psi), np.cos(theta)])
    return centre + radius * u + rng.normal(scale=noise, size=(n, 3))


def test_sphere_fit_known_answer(rng):
    c = np.array([0.3, -0.2, 0.9])
    pts = cap_points(rng, c, 0.15)
    fit = fit_sphere(pts)
    assert np.linalg.norm(fit["centre"] - c) < 0.001
    assert abs(fit["radius"] - 0.15) < 0.001
    assert fit["rms"] < 0.0003


def test_sphere_fit_rejects_outliers(rng):
    c = np.array([0.0, 0.0, 1.0])
    pts = cap_points(rng, c, 0.15)
    pts[:20] += rng.normal(scale=0.02, size=(20, 3))  # marker swaps / reflections
    alg_c, _ = fit_sphere_algebraic(pts)
    fit = fit_sphere(pts)
    assert np.linalg.norm(fit["centre"] - c) < 0.0008 < np.linalg.norm(alg_c - c) + 0.0008
    assert fit["n_inliers"] <= 385


def test_degenerate_pivot_motion(rng):
    psi = rng.uniform(0, 2 * np.pi, 200)  # a circle at fixed tilt: coplanar, pivot undetermined
    pts = np.column_stack([0.05 * np.cos(psi), 0.05 * np.sin(psi), np.full(200, 0.14)])
    with pytest.raises(CalibrationError, match="degenerate pivot motion"):
        fit_sphere(pts)
    with pytest.raises(CalibrationError, match="at least 10"):
        fit_sphere(pts[:5])


def test_board_from_corners(rng):
    T = g.make_pose(g.random_rotations(1, rng)[0], [0.1, 0.2, 0.3])
    pat = np.array([[0, 0, 0], [0.21, 0, 0], [0, 0.12, 0], [0.21, 0.12, 0.0]])
    est, rms = board_from_corners(pat, g.transform_points(T, pat) + rng.normal(scale=1e-4, size=(4, 3)))
    assert np.allclose(est, T, atol=2e-3) and rms < 3e-4
    with pytest.raises(CalibrationError, match="collinear"):
        board_from_corners(pat[[0, 1, 1]] * [1, 1, 1] + [[0, 0, 0], [0, 0, 0], [0.1, 0, 0]], pat[:3])
    with pytest.raises(CalibrationError, match="at least 3"):
        board_from_corners(pat[:2], pat[:2])


def test_pnp_known_pose(rng):
    intr = Intrinsics(540.685, 540.685, 479.5, 269.5, 960, 540)
    T = g.pose_from_euler([0.1, -0.3, 0.2], [0.05, -0.02, 1.1])
    X = rng.uniform(-0.2, 0.2, size=(60, 3))
    uv, _ = project(g.transform_points(T, X), intr)
    est, rmse, _ = solve_pnp(X, uv + rng.normal(scale=0.2, size=uv.shape), intr.K)
    assert np.linalg.norm(est[:3, 3] - T[:3, 3]) < 0.002
    assert np.rad2deg(np.linalg.norm(g.rotvec_of(g.inverse(T) @ est))) < 0.2
    assert 0.1 < rmse < 0.4
    with pytest.raises(CalibrationError, match="at least 6"):
        solve_pnp(X[:4], uv[:4], intr.K)


def test_depth_correction_known_bias(rng):
    z_true = rng.uniform(0.6, 1.8, 5000)
    z_meas = 1.01 * z_true - 0.008 + rng.normal(scale=0.002, size=5000)
    z_meas[:100] = 0.3  # flying pixels
    c = fit_depth_correction(z_meas, z_true)
    assert abs(c["scale"] - 1 / 1.01) < 0.002 and abs(c["offset_m"] - 0.008 / 1.01) < 0.002
    back = apply_depth_correction(np.array([1.01 * 1.2 - 0.008, 0.0]), c)
    assert abs(back[0] - 1.2) < 0.002 and back[1] == 0
    with pytest.raises(CalibrationError, match="range of distances"):
        fit_depth_correction(z_meas[:50], z_true[:50])


def test_icp_recovers_a_small_misalignment(rng):
    import trimesh
    mesh = trimesh.creation.box((0.12, 0.08, 0.05))
    pts, fidx = trimesh.sample.sample_surface(mesh, 3000, seed=1)
    nrm = mesh.face_normals[fidx]
    T_true = g.pose_from_euler([0.05, -0.04, 0.06], [0.004, -0.003, 0.002])
    views = []
    for _ in range(3):
        T_m2c = g.pose_from_euler(rng.uniform(-1, 1, 3), [0, 0, 0.8])
        obs = g.transform_points(T_m2c @ T_true, pts[::2]) + rng.normal(scale=0.0005, size=(1500, 3))
        views.append((T_m2c, obs))
    est, info = icp_point_to_plane(pts, nrm, views, np.eye(4), max_dist_m=0.03)
    assert np.linalg.norm(est[:3, 3] - T_true[:3, 3]) < 0.0005
    assert np.rad2deg(np.linalg.norm(g.rotvec_of(g.inverse(T_true) @ est))) < 0.1


def moving_board_log(rng, rate=100.0, duration=6.0):
    """A synthetic Vicon log: a static Kinect and a board swinging faster and faster."""
    frames = np.arange(1000, 1000 + int(duration * rate))
    t = frames / rate
    T_k = g.look_at([0, -1, 1.2], [0, 0, 1.0])
    T_kntm = T_k @ g.inverse(T_KNT_TO_KNTM)  # T_kntm_to_vcn
    ph = 2 * np.pi * (0.1 * t + 0.05 * t * t)
    pos = np.column_stack([0.25 * np.sin(ph), 0.2 * np.sin(0.7 * ph) + 0.1, 1.0 + 0.1 * np.sin(1.3 * ph)])
    R = Rotation.from_euler("xyz", np.column_stack([90 + 20 * np.sin(ph), 15 * np.cos(ph), np.zeros_like(t)]),
                            degrees=True).as_matrix()
    log = ViconLog("synthetic", rate, frames)
    log.segments["Kinect:Kinect"] = np.repeat(T_kntm[None], len(t), 0)
    log.segments["Board:Board"] = g.make_pose(R, pos)
    return log


T_KNT_TO_KNTM = g.pose_from_euler([-1.6, 0.02, 0.01], [0.02, -0.03, -0.07])


def test_sync_recovers_a_known_offset(rng):
    intr = Intrinsics(540.685, 540.685, 479.5, 269.5, 960, 540)
    log = moving_board_log(rng)
    pattern = np.column_stack([np.tile(np.arange(8), 5) * 0.03, np.repeat(np.arange(5), 8) * 0.03, np.zeros(40)])
    T_pat = g.pose_from_euler([0.2, 0.1, -0.3], [-0.1, 0.05, 0.0])  # pattern in the board marker frame
    delta = 0.0437
    t_k = np.arange(0.5, 5.0, 1 / 30.0) + 10.0 - delta  # Kinect clock
    corners = []
    for tk in t_k:
        T_b, _ = log.segment_at("Board", [tk + delta])
        T_kntm, _ = log.segment_at("Kinect", [tk + delta])
        X = g.transform_points(g.inverse(T_KNT_TO_KNTM) @ g.inverse(T_kntm[0]) @ T_b[0] @ T_pat, pattern)
        uv, _ = project(X, intr)
        corners.append(uv + rng.normal(scale=0.15, size=uv.shape))
    corners = np.stack(corners)
    res = find_offset(t_k, corners, log, T_pat, pattern, intr, search_s=0.3)
    assert abs(res["delta_s"] - delta) < 1e-4   # sub-millisecond
    assert res["final_step_s"] <= 1e-5
    assert res["rmse_px"] < 0.3
    assert res["rejected_frames"] == []         # clean frames: none left out

    # a tenth of the frames off as a whole (every corner of the frame 3 px off, each frame its
    # own way): they are left out, and the offset and the pose are recovered as from clean frames
    bad = rng.choice(len(t_k), len(t_k) // 10, replace=False)
    shaky = corners.copy()
    shaky[bad] += rng.normal(size=(len(bad), 1, 2)) * 3.0 + rng.normal(scale=1.0, size=(len(bad),) + corners.shape[1:])
    plain = find_offset(t_k, shaky, log, T_pat, pattern, intr, search_s=0.3, robust=False)
    robust = find_offset(t_k, shaky, log, T_pat, pattern, intr, search_s=0.3)
    assert sorted(robust["rejected_frames"]) == sorted(bad.tolist())
    assert abs(robust["delta_s"] - delta) < 1e-4 and robust["rmse_px"] < 0.3 < plain["rmse_px"]
    keep, posed, _ = consistent_board_frames(robust["delta_s"], t_k, shaky, log, T_pat, pattern, intr)
    assert posed.all() and np.flatnonzero(~keep).tolist() == sorted(bad.tolist())
    _, T_all = reprojection_at(robust["delta_s"], t_k, shaky, log, T_pat, pattern, intr)[:2]
    _, T_kept = reprojection_at(robust["delta_s"], t_k, shaky, log, T_pat, pattern, intr, keep)[:2]
    err_all = np.linalg.norm(g.inverse(T_all)[:3, 3] - T_KNT_TO_KNTM[:3, 3])
    err_kept = np.linalg.norm(g.inverse(T_kept)[:3, 3] - T_KNT_TO_KNTM[:3, 3])
    assert err_kept < 0.5 * err_all and err_kept < 0.001


def test_consistent_frames_flags_the_frames_off_as_a_whole(rng):
    """The robust z-score of the frames' RMSE (median + 5 x 1.4826 MAD), against a known set."""
    res = np.abs(rng.normal(0.1, 0.03, size=(120, 40)))
    res[[3, 50, 77]] += 1.5                        # three frames off as a whole
    res[10, 5] = 4.0                               # one corner of one frame: its RMSE rises to 0.64 px
    keep = consistent_frames(res)
    assert np.flatnonzero(~keep).tolist() == [3, 10, 50, 77]
    assert consistent_frames(res, k_mad=1e6).all()
    r = np.sqrt((res ** 2).mean(1))                # the rule written out
    med = np.median(r)
    assert (keep == (r <= max(med + 5 * 1.4826 * np.median(np.abs(r - med)), 2 * med, 0.05))).all()
    # noise-free or uniform residuals (MAD about 0) keep every frame
    assert consistent_frames(np.full((50, 40), 1e-10) + rng.uniform(0, 1e-12, (50, 40))).all()
    assert consistent_frames(np.full((50, 40), 0.2)).all()


def test_segment_at_flags_gaps():
    t = np.arange(10) / 100.0
    P = np.repeat(np.eye(4)[None], 10, 0)
    P[:, 0, 3] = t
    P[4:7] = np.nan  # a 3-frame gap
    out, ok = segment_at(t, P, [0.015, 0.05, 0.075, 0.2, 0.035], max_gap_s=0.02)
    assert ok.tolist() == [True, False, True, False, False]  # 0.035 s would bridge the gap
    assert np.isclose(out[0, 0, 3], 0.015) and np.isnan(out[1]).all()
