import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sixdof import geometry as g


def random_pose(rng):
    return g.make_pose(g.random_rotations(1, rng)[0], rng.normal(size=3))


def test_inverse_round_trip(rng):
    for _ in range(20):
        T = random_pose(rng)
        assert np.allclose(g.inverse(T) @ T, np.eye(4), atol=1e-12)
        assert np.allclose(T @ g.inverse(T), np.eye(4), atol=1e-12)
    Ts = np.stack([random_pose(rng) for _ in range(5)])
    assert np.allclose(g.inverse(Ts) @ Ts, np.eye(4), atol=1e-12)


def test_inverse_against_numpy(rng):
    T = random_pose(rng)
    assert np.allclose(g.inverse(T), np.linalg.inv(T), atol=1e-12)


def test_compose_is_right_to_left_frame_chaining(rng):
    T_a_to_b, T_b_to_c = random_pose(rng), random_pose(rng)
    p_a = rng.normal(size=(7, 3))
    p_c = g.transform_points(T_b_to_c, g.transform_points(T_a_to_b, p_a))
    assert np.allclose(g.transform_points(g.compose(T_b_to_c, T_a_to_b), p_a), p_c)


def test_known_rotation_catches_transpose():
    # +90 degrees about z maps the x axis onto the y axis (a transposed rotation would give -y)
    T = g.pose_from_rotvec([0, 0, np.pi / 2], [1.0, 0.0, 0.0])
    assert np.allclose(g.transform_points(T, [[1.0, 0.0, 0.0]]), [[1.0, 1.0, 0.0]])
    assert np.allclose(g.rotation_of(T), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_conversions_round_trip(rng):
    for _ in range(20):
        T = random_pose(rng)
        assert np.allclose(g.pose_from_rotvec(g.rotvec_of(T), g.translation_of(T)), T)
        assert np.allclose(g.pose_from_quaternion(g.quaternion_of(T), g.translation_of(T)), T)
        q_wxyz = g.quaternion_of(T, scalar_first=True)
        assert np.allclose(g.pose_from_quaternion(q_wxyz, g.translation_of(T), scalar_first=True), T)
        for seq in ("xyz", "ZYX"):
            assert np.allclose(g.pose_from_euler(g.euler_of(T, seq), g.translation_of(T), seq), T)
        hel, t_mm = g.vicon_helical_of(T)
        assert np.allclose(g.pose_from_vicon_helical(hel, t_mm), T)


def test_vicon_helical_units():
    # 90 deg about x, 100 mm along y
    T = g.pose_from_vicon_helical([90.0, 0, 0], [0, 100.0, 0])
    assert np.allclose(g.translation_of(T), [0, 0.1, 0])
    assert np.allclose(g.transform_points(T, [[0, 1.0, 0]]), [[0, 0.1, 1.0]])


def test_quaternion_order_known_answer():
    # 180 deg about z: (x, y, z, w) = (0, 0, 1, 0)
    T = g.pose_from_quaternion([0, 0, 1, 0])
    assert np.allclose(g.rotation_of(T), np.diag([-1, -1, 1]))
    T = g.pose_from_quaternion([0, 0, 0, 1], scalar_first=True)
    assert np.allclose(g.rotation_of(T), np.diag([-1, -1, 1]))


def test_units():
    assert g.mm_to_m(1500.0) == 1.5
    assert g.m_to_mm(0.25) == 250.0
    assert np.allclose(g.m_to_mm(g.mm_to_m([1.0, 2.0])), [1.0, 2.0])


def test_opengl_conversion():
    # an object 1 m in front of the camera: z = +1 in OpenCV, z = -1 in OpenGL; y flips too
    T_cv = g.make_pose(np.eye(3), [0.1, 0.2, 1.0])
    T_gl = g.opencv_to_opengl(T_cv)
    assert np.allclose(g.translation_of(T_gl), [0.1, -0.2, -1.0])
    assert np.allclose(g.opengl_to_opencv(T_gl), T_cv)
    assert g.is_pose(T_gl)


def test_interpolation_known_answer():
    T0 = g.make_pose(np.eye(3), [0, 0, 0])
    T1 = g.pose_from_rotvec([0, 0, np.pi / 2], [1.0, 2.0, 0])
    mid = g.interpolate_pose(0.0, T0, 2.0, T1, 0.5)
    assert np.allclose(g.rotvec_of(mid), [0, 0, np.pi / 8])
    assert np.allclose(g.translation_of(mid), [0.25, 0.5, 0])
    assert np.allclose(g.interpolate_pose(0.0, T0, 2.0, T1, 2.0), T1)


def test_interpolation_geodesic_against_scipy(rng):
    T0, T1 = random_pose(rng), random_pose(rng)
    s = 0.3
    R_ref = Rotation.from_matrix(T0[:3, :3]) * Rotation.from_rotvec(
        s * (Rotation.from_matrix(T0[:3, :3]).inv() * Rotation.from_matrix(T1[:3, :3])).as_rotvec())
    assert np.allclose(g.interpolate_pose(1.0, T0, 2.0, T1, 1.3)[:3, :3], R_ref.as_matrix())


def test_interpolation_refuses_extrapolation_and_bad_times(rng):
    Ts = np.stack([random_pose(rng) for _ in range(3)])
    with pytest.raises(ValueError, match="leave the sampled range"):
        g.interpolate_poses([0, 1, 2], Ts, [2.5])
    with pytest.raises(ValueError, match="strictly increasing"):
        g.interpolate_poses([0, 2, 1], Ts, [0.5])


def test_is_pose(rng):
    T = random_pose(rng)
    assert g.is_pose(T)
    bad = T.copy()
    bad[:3, :3] *= 1.01
    assert not g.is_pose(bad)
    refl = T.copy()
    refl[:3, 0] *= -1
    assert not g.is_pose(refl)


def test_mean_pose_against_scipy_and_antithetic_pairs(rng):

    R = Rotation.random(7, random_state=1)
    spread = Rotation.from_rotvec(rng.normal(0, 0.2, (7, 3))) * Rotation.from_matrix(R[0].as_matrix())
    T = np.stack([g.make_pose(r, t) for r, t in zip(spread.as_matrix(), rng.normal(0, 1, (7, 3)))])
    M = g.mean_pose(T)
    assert g.is_pose(M)
    assert np.allclose(M[:3, :3], spread.mean().as_matrix(), atol=1e-9)   # scipy: the same chordal mean
    assert np.allclose(M[:3, 3], T[:, :3, 3].mean(axis=0))
    # poses offset about one pose by antithetic changes average back to it
    base = g.make_pose(R[3].as_matrix(), [0.1, -0.2, 0.9])
    off = rng.normal(0, 0.05, (3, 6))
    starts = np.repeat(base[None], 6, 0)
    moved = np.concatenate([g.apply_pose_change(starts[:3], off[:, :3], off[:, 3:]),
                            g.apply_pose_change(starts[3:], -off[:, :3], -off[:, 3:])])
    assert np.allclose(g.mean_pose(moved), base, atol=1e-12)
