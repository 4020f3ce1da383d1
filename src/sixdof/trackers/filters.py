"""A filter on a tracker's output: the alpha-beta (g-h) filter with a per-frame velocity. Measured
on the deep trackers and not used by the workflow (docs/tracking.md, "A filter on the tracker's
output"); ``scripts/study_finetune.py --filter`` runs it."""
from __future__ import annotations

import numpy as np

from ..geometry import apply_pose_change, pose_change_between, pose_from_rotvec, rotvec_of
from .base import Frame, Tracker


class AlphaBetaFilter(Tracker):
    r"""Wraps a tracker whose ``reset(frame, pose)`` sets the pose its next ``track`` starts from
    (the render-and-compare trackers). Per frame, with the velocity per frame
    :math:`v = (v_t, v_r)` (metres, rotation vector in radians; the pose-change convention of
    :func:`sixdof.geometry.apply_pose_change`):

    - prediction :math:`P^- = P_{k-1} \oplus v`; the wrapped tracker starts there and returns
      its estimate :math:`Z`;
    - innovation :math:`(e_t, e_r)` = :func:`sixdof.geometry.pose_change_between` :math:`(P^-, Z)`;
    - estimate :math:`P_k = P^- \oplus (\alpha_t e_t, \alpha_r e_r)`;
    - velocity :math:`v_t \leftarrow v_t + \beta e_t`,
      :math:`R(v_r) \leftarrow \exp(\beta [e_r]_\times) R(v_r)`.

    A reset sets :math:`P` and clears :math:`v`. With :math:`\alpha_t = \alpha_r = 1` and
    :math:`\beta = 0` it returns the wrapped tracker's estimates; with :math:`\beta = 0` it is
    exponential smoothing, which trails a constant velocity :math:`u` by
    :math:`u (1 - \alpha) / \alpha`; with :math:`\beta > 0` that lag decays to zero."""

    def __init__(self, inner: Tracker, alpha_t: float, alpha_r: float, beta: float):
        for k, v in (("alpha_t", alpha_t), ("alpha_r", alpha_r)):
            if not 0.0 < float(v) <= 1.0:
                raise ValueError(f"alpha-beta filter: {k} must be in (0, 1], got {v}")
        if not 0.0 <= float(beta) <= 2.0:
            raise ValueError(f"alpha-beta filter: beta must be in [0, 2], got {beta}")
        self.inner = inner
        self.alpha_t, self.alpha_r, self.beta = float(alpha_t), float(alpha_r), float(beta)
        self.name = inner.name
        self.uses_images = inner.uses_images

    def metadata(self) -> dict:
        return {**self.inner.metadata(), "filter": {"kind": "alpha_beta", "alpha_t": self.alpha_t,
                                                    "alpha_r": self.alpha_r, "beta": self.beta}}

    def reset(self, frame: Frame, pose) -> None:
        self.inner.reset(frame, pose)
        self.pose = np.array(pose, dtype=np.float64)
        self.v_t, self.v_r = np.zeros(3), np.zeros(3)

    def track(self, frame: Frame) -> np.ndarray:
        pred = apply_pose_change(self.pose, self.v_t, self.v_r)
        self.inner.reset(frame, pred)
        e_t, e_r = pose_change_between(pred, self.inner.track(frame))
        self.pose = apply_pose_change(pred, self.alpha_t * e_t, self.alpha_r * e_r)
        self.v_t = self.v_t + self.beta * e_t
        self.v_r = rotvec_of(pose_from_rotvec(self.beta * e_r) @ pose_from_rotvec(self.v_r))
        return self.pose.copy()
