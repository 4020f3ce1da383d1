"""Rigid transforms: the one home of the project's pose conventions.

Conventions (docs/conventions.md repeats them for users):

* A pose is a 4x4 ``float64`` homogeneous matrix ``T = [[R, t], [0, 0, 0, 1]]``.
* ``T_a_to_b`` (the paper's :math:`T_a^b`) maps a point expressed in frame ``a`` into frame ``b``:
  :math:`p_b = R p_a + t`.  Composition reads right to left:
  ``T_a_to_c = T_b_to_c @ T_a_to_b``.
* Lengths are metres everywhere inside the package, converted at file boundaries by
  :mod:`sixdof.units` (re-exported here): ``mm_to_m`` / ``m_to_mm``, never a bare ``1000``.
* Camera frames follow OpenCV: x right, y down, z forward (an object in front has z > 0).
  The authors' release uses OpenGL (x right, y up, z backward):
  :func:`opencv_to_opengl` / :func:`opengl_to_opencv` convert object-to-camera poses.
* Angles are radians unless a name ends in ``_deg``.
* Quaternions are ``(x, y, z, w)`` (scalar last, as scipy) unless ``scalar_first=True``.
* Vicon "helical" angles are the rotation vector (unit axis times angle) with the angle in
  degrees, as in Vicon Nexus segment exports (RX, RY, RZ next to TX, TY, TZ in mm).

Rotation conversions use :mod:`scipy.spatial.transform`; nothing here re-derives them by hand.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from .units import MM_PER_M, m_to_mm, mm_to_m, ms_to_s, s_to_ms  # noqa: F401  (re-exported: sixdof.units is their home)

# diag(1, -1, -1, 1): flips the camera's y and z axes (OpenCV <-> OpenGL camera frame).
_CV_GL_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])


# --------------------------------------------------------------------------------------- poses
def make_pose(R=None, t_m=None) -> np.ndarray:
    """Build ``T = [[R, t], [0, 1]]`` from a 3x3 rotation and a translation in metres.

    Batched: ``R`` (..., 3, 3) and ``t_m`` (..., 3) give (..., 4, 4).
    """
    if R is None:
        R = np.eye(3)
    R = np.asarray(R, dtype=np.float64)
    batch = R.shape[:-2]
    t = np.zeros(batch + (3,)) if t_m is None else np.asarray(t_m, dtype=np.float64)
    batch = np.broadcast_shapes(batch, t.shape[:-1])
    T = np.zeros(batch + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def is_pose(T, atol: float = 1e-6) -> bool:
    """True when every ``T`` is a proper rigid transform: :math:`R^T R = I`, det R = +1, last row
    (0, 0, 0, 1), all finite."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape[-2:] != (4, 4) or not np.all(np.isfinite(T)):
        return False
    R = T[..., :3, :3]
    ortho = np.allclose(np.swapaxes(R, -1, -2) @ R, np.eye(3), atol=atol)
    det = np.allclose(np.linalg.det(R), 1.0, atol=atol)
    row = np.allclose(T[..., 3, :], [0.0, 0.0, 0.0, 1.0], atol=atol)
    return bool(ortho and det and row)


def inverse(T) -> np.ndarray:
    """Inverse of a rigid transform: :math:`T^{-1} = [[R^T, -R^T t], [0, 1]]` (batched)."""
    T = np.asarray(T, dtype=np.float64)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return make_pose(Rt, -(Rt @ T[..., :3, 3:4])[..., 0])


def compose(*Ts) -> np.ndarray:
    """Matrix product left to right: ``compose(T_b_to_c, T_a_to_b) = T_a_to_c``."""
    out = np.asarray(Ts[0], dtype=np.float64)
    for T in Ts[1:]:
        out = out @ np.asarray(T, dtype=np.float64)
    return out


def transform_points(T, points) -> np.ndarray:
    """Apply ``T`` to points (N, 3): :math:`p' = R p + t`. ``T`` may be (4, 4) or (N, 4, 4)."""
    T = np.asarray(T, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64)
    if T.ndim == 2:
        return p @ T[:3, :3].T + T[:3, 3]
    return np.einsum("nij,nj->ni", T[:, :3, :3], p) + T[:, :3, 3]


def rotation_of(T) -> np.ndarray:
    return np.asarray(T, dtype=np.float64)[..., :3, :3]


def translation_of(T) -> np.ndarray:
    return np.asarray(T, dtype=np.float64)[..., :3, 3]


# --------------------------------------------------------------------------------- conversions
def pose_from_rotvec(rotvec, t_m=None) -> np.ndarray:
    """Pose from an axis-angle vector (radians, |v| = angle) and a translation in metres."""
    return make_pose(Rotation.from_rotvec(np.asarray(rotvec, dtype=np.float64)).as_matrix(), t_m)


def rotvec_of(T) -> np.ndarray:
    """Axis-angle vector (radians) of the rotation part of ``T``; angle in [0, pi]."""
    return Rotation.from_matrix(rotation_of(T)).as_rotvec()


def pose_from_quaternion(q, t_m=None, scalar_first: bool = False) -> np.ndarray:
    """Pose from a unit quaternion, (x, y, z, w) by default or (w, x, y, z) with ``scalar_first``."""
    R = Rotation.from_quat(np.asarray(q, dtype=np.float64), scalar_first=scalar_first).as_matrix()
    return make_pose(R, t_m)


def quaternion_of(T, scalar_first: bool = False) -> np.ndarray:
    """Unit quaternion of ``T``'s rotation, with a non-negative scalar part."""
    q = Rotation.from_matrix(rotation_of(T)).as_quat(canonical=True, scalar_first=scalar_first)
    return q


def pose_from_euler(angles, t_m=None, seq: str = "xyz", degrees: bool = False) -> np.ndarray:
    """Pose from Euler angles. ``seq`` follows scipy: lower case = extrinsic (fixed axes),
    upper case = intrinsic (moving axes)."""
    R = Rotation.from_euler(seq, np.asarray(angles, dtype=np.float64), degrees=degrees).as_matrix()
    return make_pose(R, t_m)


def euler_of(T, seq: str = "xyz", degrees: bool = False) -> np.ndarray:
    return Rotation.from_matrix(rotation_of(T)).as_euler(seq, degrees=degrees)


def pose_from_vicon_helical(helical_deg, t_mm) -> np.ndarray:
    """Pose from a Vicon Nexus segment export row: helical (RX, RY, RZ), the rotation vector with
    its angle in degrees, and (TX, TY, TZ) in millimetres. Returns metres."""
    rotvec = np.deg2rad(np.asarray(helical_deg, dtype=np.float64))
    return pose_from_rotvec(rotvec, mm_to_m(t_mm))


def vicon_helical_of(T):
    """Inverse of :func:`pose_from_vicon_helical`: returns ``(helical_deg, t_mm)``."""
    return np.rad2deg(rotvec_of(T)), m_to_mm(translation_of(T))


def opencv_to_opengl(T_obj_to_cv) -> np.ndarray:
    """Object-to-camera pose in the OpenCV camera frame -> the same pose in the OpenGL camera frame
    (the authors' release): :math:`T_{gl} = \\mathrm{diag}(1, -1, -1, 1)\\, T_{cv}`."""
    return _CV_GL_FLIP @ np.asarray(T_obj_to_cv, dtype=np.float64)


def opengl_to_opencv(T_obj_to_gl) -> np.ndarray:
    """Inverse of :func:`opencv_to_opengl` (the flip is its own inverse)."""
    return _CV_GL_FLIP @ np.asarray(T_obj_to_gl, dtype=np.float64)


# ------------------------------------------------------------------------------- interpolation
def interpolate_poses(times_s, poses, query_s) -> np.ndarray:
    """Poses at ``query_s`` from timed samples: SLERP on the rotation, linear on the translation.

    For :math:`t_i \\le \\tau \\le t_{i+1}` and :math:`s = (\\tau - t_i) / (t_{i+1} - t_i)`:
    :math:`R(\\tau) = R_i \\exp(s \\log(R_i^T R_{i+1}))`,
    :math:`t(\\tau) = (1 - s) t_i + s t_{i+1}`.

    ``times_s`` must be strictly increasing. Queries outside ``[times_s[0], times_s[-1]]`` raise
    ``ValueError``: callers flag those frames instead of extrapolating.
    """
    times = np.asarray(times_s, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.float64)
    q = np.atleast_1d(np.asarray(query_s, dtype=np.float64))
    if times.ndim != 1 or poses.shape != (len(times), 4, 4):
        raise ValueError(f"need times (N,) and poses (N, 4, 4), got {times.shape} and {poses.shape}")
    if len(times) < 2:
        raise ValueError("interpolation needs at least two timed poses")
    if np.any(np.diff(times) <= 0):
        raise ValueError("interpolation times must be strictly increasing")
    if q.size and (q.min() < times[0] or q.max() > times[-1]):
        raise ValueError(
            f"query times [{q.min():.6f}, {q.max():.6f}] s leave the sampled range "
            f"[{times[0]:.6f}, {times[-1]:.6f}] s"
        )
    slerp = Slerp(times, Rotation.from_matrix(poses[:, :3, :3]))
    R = slerp(q).as_matrix()
    t = np.stack([np.interp(q, times, poses[:, k, 3]) for k in range(3)], axis=-1)
    return make_pose(R, t)


def interpolate_pose(t0_s, T0, t1_s, T1, t_s) -> np.ndarray:
    """Pose at ``t_s`` between two timed poses (see :func:`interpolate_poses`)."""
    return interpolate_poses([t0_s, t1_s], np.stack([T0, T1]), [t_s])[0]


def random_rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` rotation matrices drawn uniformly (Haar measure) on SO(3)."""
    return Rotation.random(n, rng=rng).as_matrix()


def fit_rigid(src, dst, weights=None) -> np.ndarray:
    """Least-squares rigid transform ``T`` with ``dst ~ R src + t`` (Kabsch / Umeyama without scale).

    With centroids :math:`\\bar s, \\bar d` and :math:`H = \\sum_i w_i (s_i - \\bar s)(d_i - \\bar d)^T
    = U S V^T`: :math:`R = V \\mathrm{diag}(1, 1, \\det(V U^T)) U^T`, :math:`t = \\bar d - R \\bar s`.
    Needs at least three non-collinear points.
    """
    s = np.asarray(src, dtype=np.float64)
    d = np.asarray(dst, dtype=np.float64)
    if s.shape != d.shape or s.ndim != 2 or s.shape[1] != 3 or len(s) < 3:
        raise ValueError(f"fit_rigid needs two (N >= 3, 3) arrays, got {s.shape} and {d.shape}")
    w = np.ones(len(s)) if weights is None else np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    sc, dc = w @ s, w @ d
    H = (s - sc).T @ ((d - dc) * w[:, None])
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return make_pose(R, dc - R @ sc)


def look_at(eye_m, target_m, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_cam_to_world`` of an OpenCV camera at ``eye_m`` looking at ``target_m``: z forward,
    x right, y down, with ``up`` (world) pointing up in the image."""
    eye = np.asarray(eye_m, dtype=np.float64)
    z = np.asarray(target_m, dtype=np.float64) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: viewing direction parallel to 'up'")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_pose(np.stack([x, y, z], axis=1), eye)


# ------------------------------------------------------------------- tracker pose changes
def apply_pose_change(T_obj_to_cam, dt_m, rotvec_rad) -> np.ndarray:
    """The pose change a tracker predicts, applied as the paper's release does: a camera-frame
    translation and a rotation about the object's origin,
    :math:`R' = \\Delta R \\, R`, :math:`t' = t + \\Delta t` with
    :math:`\\Delta R = \\exp([r]_\\times)`. Broadcasts over leading axes."""
    T = np.array(T_obj_to_cam, dtype=np.float64, copy=True)
    dR = Rotation.from_rotvec(np.asarray(rotvec_rad, dtype=np.float64).reshape(-1, 3)).as_matrix()
    dR = dR.reshape(T.shape[:-2] + (3, 3))
    T[..., :3, :3] = dR @ T[..., :3, :3]
    T[..., :3, 3] = T[..., :3, 3] + np.asarray(dt_m, dtype=np.float64)
    return T


def mean_pose(T) -> np.ndarray:
    r"""The mean of poses ``T`` (K, 4, 4): the mean translation and the chordal L2 mean rotation,
    :math:`\bar R = \arg\min_{R \in SO(3)} \sum_k \|R - R_k\|_F^2`, the projection of
    :math:`M = \frac{1}{K}\sum_k R_k` onto SO(3): with :math:`M = U S V^T`,
    :math:`\bar R = U \, diag(1, 1, \det(U V^T)) \, V^T`."""
    T = np.asarray(T, dtype=np.float64).reshape(-1, 4, 4)
    U, _, Vt = np.linalg.svd(T[:, :3, :3].mean(axis=0))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return make_pose(U @ D @ Vt, T[:, :3, 3].mean(axis=0))


def pose_change_between(T_from, T_to):
    """The inverse of :func:`apply_pose_change`: ``(dt_m, rotvec_rad)`` with
    :math:`\\Delta t = t_{to} - t_{from}` and :math:`\\Delta R = R_{to} R_{from}^T`."""
    T_from, T_to = np.asarray(T_from, dtype=np.float64), np.asarray(T_to, dtype=np.float64)
    dR = T_to[..., :3, :3] @ np.swapaxes(T_from[..., :3, :3], -1, -2)
    rv = Rotation.from_matrix(dR.reshape(-1, 3, 3)).as_rotvec().reshape(dR.shape[:-2] + (3,))
    return T_to[..., :3, 3] - T_from[..., :3, 3], rv
