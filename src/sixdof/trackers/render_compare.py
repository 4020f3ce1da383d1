"""Render-and-compare trackers: the deep tracker of Garon et al. 2018 and point-to-plane ICP,
both comparing the observation with the object rendered at the current estimate, in the crop
window the training pairs use (:class:`ModelCrops`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..calibration import CalibrationError, icp_point_to_plane
from ..camera import Intrinsics, crop_image, depth_to_points, object_crop_window
from ..geometry import apply_pose_change, inverse, transform_points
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
        win = self.window(pose, intr)
        crop = intr.cropped(*win, self.S)
        alb, dep, msk = self.r.render_tiles(self.key, pose[None], [crop], rgb=rgb)
        return win, crop, None if alb is None else alb[0], dep[0], msk[0]

    def observed(self, frame: Frame, win):
        """The observed colour and depth (m) in a window (nearest neighbour, zeros outside)."""
        return crop_image(frame.rgb, win, self.S), crop_image(frame.depth_m, win, self.S)


class DeepTracker(Tracker):
    """Garon et al. 2018's tracker with a trained model (:func:`sixdof.training.load_model`): per
    frame, ``iterations`` times: render at the current estimate, crop the observation with the
    same window, normalise both, predict the pose change, apply it
    (:func:`sixdof.geometry.apply_pose_change`)."""

    def __init__(self, model_dir, mesh_path, width_m: float, iterations: int = 3, device: str = "cpu", name: str | None = None):
        from ..networks import for_inference  # torch: imported by the deep tracker only
        from ..training import load_model

        net, self.meta = load_model(model_dir, device)
        self.net = for_inference(net)
        self.device, self.iterations = device, int(iterations)
        self.name = name or f"deep:{model_dir}"
        self.crops = ModelCrops(mesh_key(mesh_path), mesh_path, width_m, self.meta["margin"], self.meta["crop_px"],
                                 pair_mesh=True)

    def metadata(self) -> dict:
        return {**super().metadata(), "model": self.meta["network"], "objects": self.meta["objects"],
                "dt_m": self.meta["dt_m"], "dr_deg": self.meta["dr_deg"], "iterations": self.iterations}

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def inputs(self, frame: Frame, pose):
        """The two network inputs at ``pose``: ``(rgb_a, depth_a, rgb_b, depth_b)`` as in a pair."""
        win, crop, alb, dep, _ = self.crops.render(pose, frame.intrinsics)
        rgb_b, d_b = self.crops.observed(frame, win)
        z = pose[2, 3]
        return (*rendered_image(alb, dep, crop, z, self.crops.srgb), rgb_b, relative_depth(d_b, z))

    def tensors(self, a, da, b, db):
        """The network's two normalised inputs ``(x_pred, x_obs)`` for one pair of :meth:`inputs`."""
        from ..training import input_tensors

        return input_tensors(a[None], da[None], b[None], db[None], self.meta["mean"], self.meta["std"], self.device)

    def track(self, frame):
        import torch

        pose = self.pose
        for _ in range(self.iterations):
            if not self.crops.observable(pose):
                break
            xa, xb = self.tensors(*self.inputs(frame, pose))
            with torch.inference_mode():
                y = self.net(xa, xb).cpu().numpy()[0]
            dt, rv = decode_labels(y, self.meta["dt_m"], np.deg2rad(self.meta["dr_deg"]))
            pose = apply_pose_change(pose, dt, rv)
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
