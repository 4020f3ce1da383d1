import numpy as np
from scipy.spatial.transform import Rotation

from sixdof import geometry as g
from sixdof import metrics


def test_translation_error_known():
    T1 = g.make_pose(t_m=[0, 0, 1.0])
    T2 = g.make_pose(t_m=[0.003, 0.004, 1.0])
    assert np.isclose(metrics.translation_error_m(T1, T2), 0.005)
    t_mm, r_deg = metrics.pose_errors(T1, T2)
    assert np.isclose(t_mm, 5.0) and np.isclose(r_deg, 0.0)


def test_rotation_error_known_angles():
    I = np.eye(4)
    for deg in (0.0, 1.0, 20.0, 90.0, 179.0, 180.0):
        T = g.pose_from_rotvec(np.deg2rad(deg) * np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1, 2, -0.5]))
        assert np.isclose(metrics.rotation_error_deg(I, T), deg, atol=1e-9)


def test_rotation_error_stable_near_0_and_180():
    for angle in (1e-9, 1e-7, 1e-5):
        T = g.pose_from_rotvec([angle, 0, 0])
        assert np.isclose(metrics.rotation_error_rad(np.eye(4), T), angle, rtol=1e-6)
        T = g.pose_from_rotvec([np.pi - angle, 0, 0])
        err = metrics.rotation_error_rad(np.eye(4), T)
        assert np.isclose(err, np.pi - angle, rtol=0, atol=1e-8)
        assert np.isfinite(err)


def test_rotation_error_against_scipy_magnitude(rng):
    R1 = Rotation.random(200, rng=rng)
    R2 = Rotation.random(200, rng=rng)
    ours = metrics.rotation_angle_between(R1.as_matrix(), R2.as_matrix())
    ref = (R1.inv() * R2).magnitude()
    assert np.allclose(ours, ref, atol=1e-10)
    # symmetric, and invariant to a common left rotation
    assert np.allclose(metrics.rotation_angle_between(R2.as_matrix(), R1.as_matrix()), ref, atol=1e-10)


def test_rotation_error_never_nan_with_round_off(rng):
    R = Rotation.random(50, rng=rng).as_matrix()
    noisy = R + rng.normal(scale=1e-12, size=R.shape)
    assert np.all(np.isfinite(metrics.rotation_angle_between(R, noisy)))


def test_lost_frames_score_infinite_and_frames_before_the_start_are_not_scored():
    """NaN poses from the first valid ground truth on are lost (+inf error and jitter, kept);
    NaN poses before it are frames no protocol started the tracker on (not scored)."""
    from sixdof.metrics import jitter, lost_frames, tracking_errors

    n = 30
    gt = np.tile(np.eye(4), (n, 1, 1))
    gt[:, 0, 3] = np.arange(n) * 0.001
    valid = np.ones(n, bool)
    valid[:3] = False
    pred = gt.copy()
    pred[:3] = np.nan                      # before the first valid ground truth
    pred[10] = np.nan                      # lost
    pred[25:27] = np.nan                   # lost
    lost = lost_frames(pred, valid)
    assert np.nonzero(lost)[0].tolist() == [10, 25, 26]
    i, mm, deg = tracking_errors(pred, gt, valid, np.zeros(n, bool))
    assert i.tolist() == list(range(3, n))
    assert np.isinf(mm[np.isin(i, [10, 25, 26])]).all() and np.allclose(mm[~np.isin(i, [10, 25, 26])], 0.0)
    j, jmm, _ = jitter(pred, skip_until=20, lost=lost)
    assert j.tolist() == list(range(21, n)) and np.nonzero(np.isinf(jmm))[0].tolist() == [4, 5, 6]   # frames 25-27
    assert np.allclose(jmm[np.isfinite(jmm)], 1.0)
