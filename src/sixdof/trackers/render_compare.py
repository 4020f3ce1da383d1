"""Render-and-compare trackers: the deep tracker of Garon et al. 2018 and point-to-plane ICP,
both comparing the observation with the object rendered at the current estimate, in the crop
window the training pairs use (:class:`ModelCrops`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..calibration import CalibrationError, icp_point_to_plane
from ..camera import Intrinsics, crop_image, depth_to_points, object_crop_window
from ..geometry import apply_pose_change, inverse, m_to_mm, mean_pose, mm_to_m, transform_points
from ..meshes import crop_mesh, load_mesh
from ..render import crop_renderer
from ..synth import decode_labels, depth_normals, relative_depth, rendered_image
from .base import Frame, Tracker


class ModelCrops:
    """The object's mesh in the renderer and the crops around a pose, as the training pairs make
    them (:mod:`sixdof.synth`): one home for the crop convention of trackers and training."""

    def __init__(self, key: str, mesh_path, width_m: float, margin: float, crop_px: int, pair_mesh: bool = False):
        self.r = crop_renderer()
        self.width_m, self.margin, self.S = float(width_m), float(margin), int(crop_px)
        # a learned tracker compares with renders of the mesh its training pairs were drawn from
        self.key = f"{key}@{self.S}" if pair_mesh else key
        if not self.r.has_mesh(self.key):
            mesh = load_mesh(mesh_path)
            self.r.add_mesh(self.key, crop_mesh(mesh, self.S) if pair_mesh else mesh)
        self.srgb = self.r.albedo_is_srgb(self.key)

    MIN_Z_M = 0.05

    def observable(self, pose) -> bool:
        """Whether an estimate can be rendered and cropped at all: its origin at least
        ``MIN_Z_M`` in front of the camera. A tracker whose estimate has run off behind the camera
        keeps it (it is lost; the protocol's failure rule and resets deal with that)."""
        return bool(np.isfinite(pose).all() and pose[2, 3] > self.MIN_Z_M)

    def window(self, pose, intr: Intrinsics):
        return object_crop_window(pose[:3, 3], self.width_m, self.margin, intr)

    def render(self, pose, intr: Intrinsics, rgb: bool = True):
        """``(window, crop intrinsics, albedo or None, depth m, mask)`` of the render at ``pose``;
        ``rgb=False`` renders depth only."""
        wins, crops, alb, dep, msk = self.render_many(pose[None], intr, rgb)
        return wins[0], crops[0], None if alb is None else alb[0], dep[0], msk[0]

    def render_many(self, poses, intr: Intrinsics, rgb: bool = True):
        """:meth:`render` at each of ``poses`` (K, 4, 4) in one render call: lists of windows and
        crop intrinsics, and ``(K, S, S)`` arrays (albedo None with ``rgb=False``)."""
        wins = [self.window(P, intr) for P in poses]
        crops = [intr.cropped(*w, self.S) for w in wins]
        alb, dep, msk = self.r.render_tiles(self.key, poses, crops, rgb=rgb)
        return wins, crops, alb, dep, msk

    def observed(self, frame: Frame, win):
        """The observed colour and depth (m) in a window (nearest neighbour, zeros outside)."""
        return crop_image(frame.rgb, win, self.S), crop_image(frame.depth_m, win, self.S)


def pose_sample_offsets(count: int, sigma_t_m: float, sigma_r_rad: float, seed: int = 0) -> np.ndarray:
    r"""(count, 6) pose changes ``(dt_m, rotvec_rad)`` about which :class:`DeepTracker` samples its
    estimate: none (zeros) for ``count`` 1; else ``count // 2`` directions drawn once from
    :math:`N(0, I_6)` (generator ``seed``), scaled to ``sigma_t_m`` / ``sigma_r_rad`` per 3 axes
    (:math:`\sigma / \sqrt 3` per axis), with their negatives (antithetic: the offsets sum to
    zero), plus the zero offset when ``count`` is odd. Deterministic, so a static scene gives
    the same estimate from the same start."""
    if count < 1:
        raise ValueError(f"pose samples: count must be at least 1, got {count}")
    half = np.random.default_rng(seed).standard_normal((count // 2, 6)) / np.sqrt(3.0)
    half *= np.repeat([float(sigma_t_m), float(sigma_r_rad)], 3)
    out = np.concatenate([half, -half] + ([np.zeros((1, 6))] if count % 2 else []))
    return out


def truncated_residuals(observed_m, rendered_m, truncation_m: float) -> np.ndarray:
    r"""The per-pixel truncated depth residuals (K, S, S), metres, of K renders ``rendered_m``
    against one observation ``observed_m`` (S, S): :math:`\min(|D_o(u) - D_k(u)|, \tau)`, and
    :math:`\tau` where :math:`D_o(u) = 0` (no observed depth)."""
    d_o = np.asarray(observed_m, np.float64)[None]
    r = np.minimum(np.abs(d_o - np.asarray(rendered_m, np.float64)), float(truncation_m))
    return np.where(d_o > 0, r, float(truncation_m))


def truncated_depth_residual(observed_m, rendered_m, mask, truncation_m: float, min_pixels: int = 10) -> np.ndarray:
    r"""The mean truncated depth residual of each of K renders against one observation, in metres:
    over the render's object pixels :math:`M_k` (``mask`` (K, S, S)),

    .. math:: c_k = \frac{1}{|M_k|} \sum_{u \in M_k} \min(|D_o(u) - D_k(u)|, \tau)

    with ``observed_m`` :math:`D_o` (S, S) and ``rendered_m`` :math:`D_k` (K, S, S) in metres and
    :math:`\tau` = ``truncation_m``. A pixel with no observed depth (:math:`D_o = 0`) counts
    :math:`\tau`, as an occluder in front does (its residual is over :math:`\tau`), so that a pose
    cannot lower its cost by hiding its pixels behind an occluder or a hole. :math:`c_k = \infty`
    where :math:`|M_k|` < ``min_pixels``. The truncated residual of a robust registration cost
    (as in truncated-signed-distance fusion): a pixel off by more than :math:`\tau` says only that
    it does not fit."""
    return _mean_over_masks(truncated_residuals(observed_m, rendered_m, truncation_m), mask, min_pixels)


def _mean_over_masks(r, mask, min_pixels: int = 10) -> np.ndarray:
    """(K,) the mean of residuals ``r`` (K, S, S) over each ``mask`` (K, S, S); inf under ``min_pixels``."""
    m = np.asarray(mask, bool)
    n = m.reshape(len(m), -1).sum(axis=1)
    total = np.where(m, r, 0.0).reshape(len(m), -1).sum(axis=1)
    return np.where(n >= int(min_pixels), total / np.maximum(n, 1), np.inf)


STEPS = ("full", "half", "rotation", "none")  # the depth check's candidates, in the order of step_candidates


def step_candidates(pose, new) -> np.ndarray:
    r"""The depth check's candidates for one step from ``pose`` to ``new`` (4, 4): ``(4, 4, 4)``,
    in the order of :data:`STEPS`: the full step ``new``; the half step
    (:func:`sixdof.geometry.mean_pose` of the two); the full step's rotation alone,
    :math:`[R' \mid t]` (the new orientation about the object's origin, which stays where
    ``pose`` puts it); and ``pose``.

    The rotation-alone candidate is there because the network's translation is the part an
    occluder corrupts: with a panel over half the object, its step moves the estimate 15-20 mm
    towards the visible side and away from the camera while its rotation still turns the estimate
    with the object (docs/tracking.md, "The rotation alone as a candidate")."""
    rot = np.array(pose, dtype=np.float64)
    rot[:3, :3] = np.asarray(new)[:3, :3]
    return np.stack([new, mean_pose(np.stack([pose, new])), rot, pose])


ROTATION_Z = 1.96  # the rotation alone must beat the best other candidate by this many standard errors
HIDDEN_SHARE = 0.5  # where this share of the estimate's pixels is hidden, its translation stays


def hidden_share(observed_m, rendered_m, mask, truncation_m: float) -> float:
    r"""The share of a render's object pixels (``mask`` (S, S)) that something hides: the
    observed depth :math:`D_o` lies more than :math:`\tau` (``truncation_m``) in front of the
    render's :math:`D`, :math:`0 < D_o(u) < D(u) - \tau`; 0 for an empty mask."""
    m = np.asarray(mask, bool)
    d_o = np.asarray(observed_m, np.float64)
    front = m & (d_o > 0) & (d_o < np.asarray(rendered_m, np.float64) - float(truncation_m))
    return float(front.sum() / m.sum()) if m.any() else 0.0


def _lowest(c, among) -> int:
    """The index in ``among`` of the lowest cost ``c``, a tie going to the later one."""
    among = list(among)
    return among[int(len(among) - 1 - np.argmin(np.asarray(c)[among][::-1]))]


def best_step(observed_m, rendered_m, mask, truncation_m: float, rotation_z: float = ROTATION_Z,
              hidden: float = HIDDEN_SHARE) -> int:
    r"""The index (into :data:`STEPS`) of the candidate of :func:`step_candidates` whose render
    fits best (:func:`truncated_depth_residual`); a tie goes to the later candidate, the smaller
    step (the order ends with no step). Costs tie in practice only where no pixel of any candidate
    fits (all count the truncation: the object hidden, as lego behind a panel): the depth says
    nothing for a step there, so the estimate stays.

    The rotation alone (a candidate the network's own step does not make: its orientation with a
    translation the network disagrees with) is kept only where the pixels support it: over the
    union :math:`U` of its silhouette and that of the best other candidate :math:`j`, with
    :math:`r_k(u)` the truncated residual (:func:`truncated_residuals`; :math:`\tau` outside
    candidate k's silhouette), the per-pixel gain :math:`g(u) = r_j(u) - r_{rot}(u)` must have a
    mean above ``rotation_z`` standard errors, :math:`\bar g > z\, s_g / \sqrt{|U|}` (a one-sided
    test at 2.5 % for 1.96); else :math:`j` is kept. Where a quarter of the object is visible, a
    turn decided by a few dozen pixels is as likely wrong as right (docs/tracking.md, "The rotation
    alone as a candidate").

    Where at least ``hidden`` of the estimate's pixels are hidden (:func:`hidden_share`: a panel,
    a hand in front), the translation stays: the candidates are the rotation alone (under the same
    test, against the estimate) and the estimate. What is left visible there is a sliver of the
    object beside the table, the wall and the occluder's edge, and a step that slides the
    silhouette onto a surface at the object's depth fits more pixels than the truth does: on dog's
    75 % occlusion sequences the network's steps were kept 25-100 mm off with a significant gain
    (docs/tracking.md, "Heavy occlusion: the translation stays"). ``hidden`` above 1 turns
    this off."""
    res = truncated_residuals(observed_m, rendered_m, truncation_m)
    c = _mean_over_masks(res, mask)                 # truncated_depth_residual, the residuals kept
    if len(c) != len(STEPS):
        return _lowest(c, range(len(c)))
    ir, none = STEPS.index("rotation"), STEPS.index("none")
    among = list(range(len(c)))
    if hidden_share(observed_m, rendered_m[none], mask[none], truncation_m) >= hidden:
        among = [ir, none]
    k = _lowest(c, among)
    if k != ir:
        return k
    j = _lowest(c, [i for i in among if i != ir])
    m = np.asarray(mask, bool)
    r = np.where(m, res, float(truncation_m))
    g = (r[j] - r[ir])[m[ir] | m[j]]
    if len(g) > 1 and g.mean() > rotation_z * g.std(ddof=1) / np.sqrt(len(g)):
        return k
    return j


class DeepTracker(Tracker):
    r"""Garon et al. 2018's tracker with a trained model (:func:`sixdof.training.load_model`): per
    frame, ``iterations`` times: render at the current estimate, crop the observation with the
    same window, normalise both, predict the pose change, apply it
    (:func:`sixdof.geometry.apply_pose_change`).

    With ``pose_samples`` K > 1 each iteration starts from K poses about the estimate
    (:func:`pose_sample_offsets`: ``sample_mm``, ``sample_deg``), predicts and applies the pose
    change from each (one render call, one batch through the network) and takes their mean
    (:func:`sixdof.geometry.mean_pose`): an average over the network's response near the
    estimate, which cuts the frame-to-frame jitter its single prediction has.

    With ``depth_check_mm`` :math:`\tau` (not None) each iteration's update is checked against the
    observed depth, a line search over the network's step: of the estimate :math:`P`, the full
    step :math:`P'`, the half step :math:`\bar P(P, P')` (:func:`sixdof.geometry.mean_pose` of
    the two) and the full step's rotation alone :math:`[R' \mid t]` (:func:`step_candidates`), it
    keeps the one whose render fits the observation best (:func:`truncated_depth_residual`, all
    rendered in the window of :math:`P`), a tie going to the later candidate of :data:`STEPS`;
    the rotation alone only where its gain is significant, and no translation where most of the
    object is hidden (:func:`best_step`). The authors' tracker applies every step (``None``); the
    check keeps a step that makes the render fit the observed depth worse out of the estimate
    (docs/tracking.md, "The depth check"). :attr:`steps` counts the steps kept: ``full``,
    ``half``, ``rotation``, ``none``.

    Two savings leave the result unchanged. An iteration's inputs depend only on the frame and the
    estimate, so once the check keeps no step the frame's remaining iterations would repeat it:
    the loop stops there and counts them as ``none``. With one prediction (``pose_samples`` 1)
    the network's render at :math:`P` is the check's candidate :math:`P`, in the same window, so
    the check renders only the other three."""

    def __init__(self, model_dir, mesh_path, width_m: float, iterations: int = 3, device: str = "cpu", name: str | None = None,
                 pose_samples: int = 1, sample_mm: float = 3.0, sample_deg: float = 3.0,
                 depth_check_mm: float | None = None):
        from ..networks import for_inference  # torch: imported by the deep tracker only
        from ..training import load_model

        net, self.meta = load_model(model_dir, device)
        self.net = for_inference(net)
        self.device, self.iterations = device, int(iterations)
        self.offsets = pose_sample_offsets(int(pose_samples), mm_to_m(sample_mm), np.deg2rad(sample_deg))
        self.name = name or f"deep:{model_dir}"
        self.crops = ModelCrops(mesh_key(mesh_path), mesh_path, width_m, self.meta["margin"], self.meta["crop_px"],
                                 pair_mesh=True)
        self.check_m = None if depth_check_mm is None else mm_to_m(depth_check_mm)
        self.steps = dict.fromkeys(STEPS, 0)

    def metadata(self) -> dict:
        return {**super().metadata(), "model": self.meta["network"], "objects": self.meta["objects"],
                "dt_m": self.meta["dt_m"], "dr_deg": self.meta["dr_deg"], "iterations": self.iterations,
                "pose_samples": len(self.offsets),
                "depth_check_mm": None if self.check_m is None else float(m_to_mm(self.check_m))}

    def stats(self) -> dict:
        """The depth check's kept steps so far (:attr:`steps`); none without the check."""
        return dict(self.steps) if self.check_m is not None else {}

    def checked_step(self, frame: Frame, pose, new, seen=None):
        """The depth check (class docstring): ``(k, pose)``, the index into :data:`STEPS` of the
        candidate of :func:`step_candidates` (from ``pose`` to ``new``, the full step) whose render
        fits the frame's depth best, and that candidate. ``seen``: ``(window, depth m, mask, observed
        depth m)`` of the render at ``pose`` already made (:meth:`render_inputs`), whose candidate
        ``pose`` is then not rendered again."""
        cand = step_candidates(pose, new)
        if seen is None:
            win = self.crops.window(pose, frame.intrinsics)
            _, d_obs = self.crops.observed(frame, win)
            todo = cand
        else:
            win, d_at, m_at, d_obs = seen
            todo = cand[:-1]
        crop = frame.intrinsics.cropped(*win, self.crops.S)
        _, dep, msk = self.crops.r.render_tiles(self.crops.key, todo, [crop] * len(todo), rgb=False)
        if seen is not None:
            dep, msk = np.concatenate([dep, d_at[None]]), np.concatenate([msk, m_at[None]])
        k = best_step(d_obs, dep, msk, self.check_m)
        self.steps[STEPS[k]] += 1
        return k, cand[k]

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def render_inputs(self, frame: Frame, poses):
        """:meth:`inputs`, and what they were made from: ``(inputs, windows, depth m (K, S, S),
        mask (K, S, S), observed depths m)`` of the renders at ``poses``."""
        wins, crops, alb, dep, msk = self.crops.render_many(poses, frame.intrinsics)
        obs = [self.crops.observed(frame, w) for w in wins]
        z = poses[:, 2, 3][:, None, None]
        rgb_a, d_a = rendered_image(alb, dep, crops, z, self.crops.srgb)
        d_obs = [o[1] for o in obs]
        net_in = (rgb_a, d_a, np.stack([o[0] for o in obs]), relative_depth(np.stack(d_obs), z))
        return net_in, wins, dep, msk, d_obs

    def inputs(self, frame: Frame, poses):
        """The network inputs at each of ``poses`` (K, 4, 4): ``(rgb_a, depth_a, rgb_b, depth_b)``,
        batches of K, as in a pair."""
        return self.render_inputs(frame, poses)[0]

    def tensors(self, a, da, b, db):
        """The network's two normalised inputs ``(x_pred, x_obs)`` for a batch of :meth:`inputs`."""
        from ..networks import channels_last
        from ..training import input_tensors

        return channels_last(*input_tensors(a, da, b, db, self.meta["mean"], self.meta["std"], self.device))

    def predict(self, frame: Frame, pose):
        """One iteration's network step from ``pose``: ``(new, seen)``, the mean of the predicted
        poses from the K starts about ``pose`` (:attr:`offsets`), and, with one prediction, what
        :meth:`checked_step` can reuse of the render at ``pose`` (else None)."""
        import torch

        centred = not self.offsets.any()  # one prediction, from the estimate itself
        starts = pose[None] if centred else apply_pose_change(np.repeat(pose[None], len(self.offsets), 0),
                                                              self.offsets[:, :3], self.offsets[:, 3:])
        net_in, wins, dep, msk, d_obs = self.render_inputs(frame, starts)
        xa, xb = self.tensors(*net_in)
        with torch.inference_mode():
            y = self.net(xa, xb).cpu().numpy()
        dt, rv = decode_labels(y, self.meta["dt_m"], np.deg2rad(self.meta["dr_deg"]))
        return mean_pose(apply_pose_change(starts, dt, rv)), ((wins[0], dep[0], msk[0], d_obs[0]) if centred else None)

    def track(self, frame):
        pose = self.pose
        for i in range(self.iterations):
            if not self.crops.observable(pose):
                break
            new, seen = self.predict(frame, pose)
            if self.check_m is None:
                pose = new
                continue
            k, pose = self.checked_step(frame, pose, new, seen)
            if STEPS[k] == "none":  # the remaining iterations would see the same inputs again
                self.steps["none"] += self.iterations - 1 - i
                break
        self.pose = pose
        return pose.copy()


class ICPTracker(Tracker):
    """Point-to-plane ICP: the model's surface visible at the previous pose (rendered in the crop)
    against the observed depth points inside the crop, near the object
    (:func:`sixdof.calibration.icp_point_to_plane`); keeps the previous pose when too few points
    match."""

    name = "icp"

    def __init__(self, mesh_path, width_m: float, crop_px: int = 64, margin: float = 0.1, max_dist_m: float = 0.02,
                 n_iter: int = 10, min_points: int = 50):
        self.crops = ModelCrops(mesh_key(mesh_path), mesh_path, width_m, margin, crop_px)
        self.max_dist_m, self.n_iter, self.min_points = max_dist_m, n_iter, min_points
        self.width_m = float(width_m)

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def track(self, frame):
        pose = self.pose
        if not self.crops.observable(pose):
            return pose.copy()
        win, crop, _, dep, msk = self.crops.render(pose, frame.intrinsics, rgb=False)
        if msk.sum() < self.min_points:
            return pose.copy()
        model_cam, pix = depth_to_points(dep, crop)
        nrm_cam = depth_normals(dep, crop)[pix[:, 0], pix[:, 1]]
        T_cam_to_obj = inverse(pose)
        model = transform_points(T_cam_to_obj, model_cam)
        normals = nrm_cam @ T_cam_to_obj[:3, :3].T
        _, d_obs = self.crops.observed(frame, win)
        near = np.abs(d_obs - pose[2, 3]) < self.width_m
        obs, _ = depth_to_points(np.where(near, d_obs, 0.0), crop)
        try:
            T, _ = icp_point_to_plane(model, normals, [(np.eye(4), obs)], pose, max_dist_m=self.max_dist_m,
                                      n_iter=self.n_iter, min_points=self.min_points)
        except CalibrationError:
            return pose.copy()
        self.pose = T
        return T.copy()


def mesh_key(mesh_path) -> str:
    """The renderer key of a tracked mesh: ``track_<object folder>``."""
    return "track_" + (Path(mesh_path).parent.name or Path(mesh_path).stem)
