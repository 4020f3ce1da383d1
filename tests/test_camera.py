import cv2
import numpy as np
import pytest

from sixdof import geometry as g
from sixdof.camera import (
    Intrinsics,
    backproject,
    depth_m_to_mm,
    depth_mm_to_m,
    depth_to_points,
    object_crop_window,
    project,
    register_depth,
)

# Kinect V2 depth camera, libfreenect2 defaults (REFERENCE.md)
KINECT_DEPTH = Intrinsics(365.456, 365.456, 254.878, 205.395, 512, 424, (0.0905, -0.2682, 0.0, 0.0, 0.0951))
KINECT_COLOR_HALF = Intrinsics(540.685, 540.685, 479.5, 269.5, 960, 540)


def test_project_matches_opencv(rng):
    intr = Intrinsics(500, 480, 320.3, 241.7, 640, 480, (0.09, -0.27, 0.001, -0.002, 0.095))
    pts = np.column_stack([rng.uniform(-0.4, 0.4, 100), rng.uniform(-0.3, 0.3, 100), rng.uniform(0.5, 2, 100)])
    uv, z = project(pts, intr)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), intr.K, np.array(intr.dist))
    assert np.allclose(uv, ref.reshape(-1, 2), atol=1e-9)
    assert np.allclose(z, pts[:, 2])


def test_backproject_round_trip(rng):
    pts = np.column_stack([rng.uniform(-0.5, 0.5, 200), rng.uniform(-0.4, 0.4, 200), rng.uniform(0.5, 3, 200)])
    uv, z = project(pts, KINECT_DEPTH)
    assert np.allclose(backproject(uv, z, KINECT_DEPTH), pts, atol=1e-8)


def test_project_behind_camera_is_nan():
    uv, _ = project([[0, 0, -1.0]], KINECT_COLOR_HALF)
    assert np.isnan(uv).all()


def test_depth_to_points_of_a_plane():
    intr = KINECT_DEPTH
    depth = np.full(intr.shape, 1.25, dtype=np.float32)
    depth[:10] = 0
    pts, pix = depth_to_points(depth, intr)
    assert len(pts) == (intr.height - 10) * intr.width
    assert np.allclose(pts[:, 2], 1.25)
    uv, _ = project(pts, intr)
    assert np.allclose(uv, pix[:, ::-1], atol=1e-6)  # each point projects back onto its pixel


def test_depth_units_round_trip():
    d_mm = np.array([[0, 1, 1234, 65535]], dtype=np.uint16)
    d_m = depth_mm_to_m(d_mm)
    assert np.allclose(d_m, [[0, 0.001, 1.234, 65.535]])
    assert np.array_equal(depth_m_to_mm(d_m), d_mm)
    with pytest.raises(TypeError):
        depth_mm_to_m(d_m)  # metres passed where millimetres are expected


def test_register_identity_keeps_depth():
    intr = KINECT_DEPTH.undistorted()
    depth = np.zeros(intr.shape, np.float32)
    depth[100:300, 150:400] = 1.5
    out = register_depth(depth, intr, intr, np.eye(4), splat_px=1)
    assert np.allclose(out, depth, atol=1e-6)


def test_register_plane_against_analytic():
    # a fronto-parallel wall 2 m in front of the depth camera; the colour camera sits 52 mm to its
    # left (the Kinect V2 baseline), rotated 2 degrees about y
    src, dst = KINECT_DEPTH, KINECT_COLOR_HALF
    depth = np.full(src.shape, 2.0, np.float32)
    T_d_to_c = g.pose_from_rotvec([0, np.deg2rad(2.0), 0], [0.052, 0, 0])
    out = register_depth(depth, src, dst, T_d_to_c)
    # analytic: the plane n.p = d in the colour frame, with n = R e_z, d = 2 + n.t
    n = T_d_to_c[:3, :3] @ [0, 0, 1.0]
    d = 2.0 + n @ T_d_to_c[:3, 3]
    u, v = np.meshgrid(np.arange(dst.width), np.arange(dst.height))
    rays = np.stack([(u - dst.cx) / dst.fx, (v - dst.cy) / dst.fy, np.ones_like(u, float)], -1)
    z_ref = d / (rays @ n)
    valid = out > 0
    assert valid.mean() > 0.6  # the depth camera's field covers most of the colour image's height
    assert np.abs(out[valid] - z_ref[valid]).max() < 0.005
    # the interior is hole-free thanks to splatting
    assert valid[200:340, 300:660].all()


def test_register_carries_values_like_a_second_pass():
    # a mask registered in the same pass equals registering the masked depth on its own, where
    # the masked region is in front (a second pass cannot see what the first one hides)
    src, dst = KINECT_DEPTH, KINECT_COLOR_HALF
    depth = np.full(src.shape, 2.0, np.float32)
    depth[150:250, 200:300] = 1.0
    mask = np.zeros(src.shape, bool)
    mask[150:250, 200:300] = True
    T_d_to_c = g.pose_from_rotvec([0, np.deg2rad(2.0), 0], [0.052, 0, 0])
    reg, reg_mask = register_depth(depth, src, dst, T_d_to_c, values=mask)
    assert np.array_equal(reg, register_depth(depth, src, dst, T_d_to_c))
    second = register_depth(np.where(mask, depth, 0.0), src, dst, T_d_to_c) > 0
    assert reg_mask.dtype == bool and reg_mask.sum() > 1000
    assert np.array_equal(reg_mask, second)


def test_resized_and_cropped_intrinsics_project_consistently(rng):
    intr = Intrinsics(1081.37, 1081.37, 959.5, 539.5, 1920, 1080)
    half = intr.resized(960, 540)
    assert np.isclose(half.fx, 540.685) and np.isclose(half.cx, 479.5)
    p = np.array([[0.05, -0.02, 0.9]])
    u_full, _ = project(p, intr)
    u0, v0, side = object_crop_window(p[0], 0.2, 0.0, intr)
    crop = intr.cropped(u0, v0, side, 150)
    uc, _ = project(p, crop)
    # the object origin sits at the centre of the crop
    assert np.allclose(uc, [[74.5, 74.5]], atol=1e-9)
    # a point maps consistently: crop pixel = (full pixel + 1/2 - corner) * scale - 1/2
    q = np.array([[0.09, 0.01, 0.95]])
    uq, _ = project(q, intr)
    uq_c, _ = project(q, crop)
    assert np.allclose(uq_c, (uq + 0.5 - [u0, v0]) * 150 / side - 0.5)
    assert np.isclose(side, 1081.37 * 0.2 / 0.9)
