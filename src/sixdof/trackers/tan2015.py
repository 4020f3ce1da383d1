"""The temporal random-forest tracker after Tan, Tombari, Ilic and Navab (ICCV 2015)."""
from __future__ import annotations

import numpy as np

from ..geometry import apply_pose_change, pose_change_between
from ..synth import SYNTH_CAMERA, crop_windows, decode_labels, encode_labels, sample_pose_changes, sphere_poses
from .base import Tracker
from .render_compare import ModelCrops, mesh_key


class RandomForestTracker(Tracker):
    """A temporal random-forest tracker after Tan, Tombari, Ilic & Navab (ICCV 2015): forests regress
    the pose change from depth differences at points on the model's visible surface.

    Features, for a previous pose P and its crop window: on a ``grid`` x ``grid`` lattice of crop
    pixels, where the model rendered at P is visible (points of its visible surface),
    :math:`f_k = \\mathrm{clip}(D_{obs} - D_P, \\pm 5\\,\\mathrm{cm})`, the observed depth minus the
    model's; and where the render is empty, :math:`g_k = \\mathrm{clip}(D_{obs} - z_P, \\pm 5\\,
    \\mathrm{cm})`, relative to the object's depth (the object showing where the model is not).
    Missing values are ``+5 cm``. Targets: the pose change from P to the true pose (``dt / Dt``,
    ``r / Dr``, :func:`sixdof.synth.encode_labels`). Training renders the object at random poses
    on the sphere (:func:`sixdof.synth.sphere_poses`), moves them back by sampled changes to get P,
    and learns to go forward again. Tracking applies ``iterations`` predictions per frame."""

    name = "tan2015"
    CLIP_M = 0.05

    def __init__(self, mesh_path, width_m: float, grid: int = 20, crop_px: int = 48, margin: float = 0.1,
                 iterations: int = 2, dt_m: float = 0.02, dr_deg: float = 10.0, n_train: int = 3000,
                 n_trees: int = 40, seed: int = 0, threads: int = 1):
        from sklearn.ensemble import RandomForestRegressor

        self.crops = ModelCrops(mesh_key(mesh_path), mesh_path, width_m, margin, crop_px)
        g = (np.arange(grid) + 0.5) * crop_px / grid
        self.grid = np.floor(g).astype(int)
        self.iterations, self.dt_m, self.dr_rad = int(iterations), float(dt_m), float(np.deg2rad(dr_deg))
        X, Y = self._training_set(int(n_train), np.random.default_rng(seed))
        self.forest = RandomForestRegressor(n_estimators=n_trees, min_samples_leaf=3, max_features=0.3,
                                            random_state=seed, n_jobs=threads).fit(X, Y)

    def metadata(self) -> dict:
        return {**super().metadata(), "trees": self.forest.n_estimators, "features": int(self.forest.n_features_in_),
                "dt_m": self.dt_m, "iterations": self.iterations}

    def _features(self, depth_obs_m, render_depth_m, z_centre_m: float) -> np.ndarray:
        C = self.CLIP_M
        d = depth_obs_m[np.ix_(self.grid, self.grid)]
        r = render_depth_m[np.ix_(self.grid, self.grid)]
        on = r > 0
        f = np.where(on & (d > 0), np.clip(d - r, -C, C), C)
        g = np.where(~on & (d > 0), np.clip(d - z_centre_m, -C, C), C)
        return np.concatenate([f.ravel(), g.ravel()]).astype(np.float32)

    def _training_set(self, n, rng):
        T_true = sphere_poses(rng, n, (0.5, 1.3))
        dt, rv = sample_pose_changes(rng, n, self.dt_m, self.dr_rad, "paper")
        # the previous pose P undoes the change: R_P = exp(-[r]x) R, t_P = t - dt
        T_prev = apply_pose_change(apply_pose_change(T_true, -dt, np.zeros_like(rv)), np.zeros_like(dt), -rv)
        dt_true, rv_true = pose_change_between(T_prev, T_true)
        crops = crop_windows(T_prev, self.crops.width_m, self.crops.margin, SYNTH_CAMERA, self.crops.S)
        X = np.empty((n, 2 * len(self.grid) ** 2), np.float32)
        r = self.crops.r
        for s in range(0, n, 200):
            sl = slice(s, min(n, s + 200))
            _, d_obs, _ = r.render_tiles(self.crops.key, T_true[sl], crops[sl], rgb=False)
            _, d_prev, _ = r.render_tiles(self.crops.key, T_prev[sl], crops[sl], rgb=False)
            for j, i in enumerate(range(sl.start, sl.stop)):
                X[i] = self._features(d_obs[j], d_prev[j], T_prev[i, 2, 3])
        return X, encode_labels(dt_true, rv_true, self.dt_m, self.dr_rad)

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def track(self, frame):
        pose = self.pose
        for _ in range(self.iterations):
            if not self.crops.observable(pose):
                break
            win, crop, _, dep, _ = self.crops.render(pose, frame.intrinsics, rgb=False)
            _, d_obs = self.crops.observed(frame, win)
            y = self.forest.predict(self._features(d_obs, dep, pose[2, 3])[None])[0]
            dt, rv = decode_labels(y, self.dt_m, self.dr_rad)
            pose = apply_pose_change(pose, dt, rv)
        self.pose = pose
        return pose.copy()
