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
