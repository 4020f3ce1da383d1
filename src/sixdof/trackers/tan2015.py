"""The temporal random-forest tracker after Tan, Tombari, Ilic and Navab (ICCV 2015), and its
forest as a model of the run: trained once per object by its own rule (``train_forest``), saved
as plain arrays (no pickle) and loaded by the tracking jobs like the deep models.

The tracker regresses the pose change from depth differences at points on the model's visible
surface. Features, for a previous pose P and its crop window: on a ``grid`` x ``grid`` lattice
of crop pixels, where the model rendered at P is visible (points of its visible surface),
:math:`f_k = \\mathrm{clip}(D_{obs} - D_P, \\pm 5\\,\\mathrm{cm})`, the observed depth minus the
model's; and where the render is empty, :math:`g_k = \\mathrm{clip}(D_{obs} - z_P, \\pm 5\\,
\\mathrm{cm})`, relative to the object's depth (the object showing where the model is not).
Missing values are ``+5 cm``. Targets: the pose change from P to the true pose (``dt / Dt``,
``r / Dr``, :func:`sixdof.synth.encode_labels`). Training renders the object at random poses on
the sphere (:func:`sixdof.synth.sphere_poses`), moves them back by sampled changes to get P, and
learns to go forward again. Tracking applies ``iterations`` predictions per frame.

Saved forest (``model_dir/forest.npz``, read with ``allow_pickle=False``): every tree's nodes
concatenated, ``left``, ``right`` (absolute node indices, -1 at a leaf), ``feature``,
``threshold`` and ``value`` (n_nodes, 6), with ``roots`` (the first node of each tree). The
prediction is the mean over trees of the leaf reached by going left where
:math:`x_{feature} \\le threshold` (scikit-learn's rule; :func:`predict_forest`).
``model_dir/model.json`` holds the feature and label settings.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import atomic
from ..formats import read_json
from ..geometry import apply_pose_change, mm_to_m, pose_change_between
from ..synth import SYNTH_CAMERA, crop_windows, decode_labels, encode_labels, sample_pose_changes, sphere_poses
from .base import Tracker
from .render_compare import ModelCrops, mesh_key

CLIP_M = 0.05
FOREST_FILE, META_FILE = "forest.npz", "model.json"


def lattice(grid: int, crop_px: int) -> np.ndarray:
    """Crop pixel indices of the ``grid`` x ``grid`` feature lattice (cell centres)."""
    return np.floor((np.arange(grid) + 0.5) * crop_px / grid).astype(int)


def features(depth_obs_m, render_depth_m, z_centre_m: float, idx) -> np.ndarray:
    """The feature vector (module docstring) of one crop: observed and rendered depth (m)."""
    d = depth_obs_m[np.ix_(idx, idx)]
    r = render_depth_m[np.ix_(idx, idx)]
    on = r > 0
    f = np.where(on & (d > 0), np.clip(d - r, -CLIP_M, CLIP_M), CLIP_M)
    g = np.where(~on & (d > 0), np.clip(d - z_centre_m, -CLIP_M, CLIP_M), CLIP_M)
    return np.concatenate([f.ravel(), g.ravel()]).astype(np.float32)


def training_set(crops: ModelCrops, idx, n: int, dt_m: float, dr_rad: float, rng):
    """``(X, Y)``: features and labels of ``n`` synthetic perturbations (module docstring)."""
    T_true = sphere_poses(rng, n, (0.5, 1.3))
    dt, rv = sample_pose_changes(rng, n, dt_m, dr_rad, "paper")
    # the previous pose P undoes the change: R_P = exp(-[r]x) R, t_P = t - dt
    T_prev = apply_pose_change(apply_pose_change(T_true, -dt, np.zeros_like(rv)), np.zeros_like(dt), -rv)
    dt_true, rv_true = pose_change_between(T_prev, T_true)
    windows = crop_windows(T_prev, crops.width_m, crops.margin, SYNTH_CAMERA, crops.S)
    X = np.empty((n, 2 * len(idx) ** 2), np.float32)
    for s in range(0, n, 200):
        sl = slice(s, min(n, s + 200))
        _, d_obs, _ = crops.r.render_tiles(crops.key, T_true[sl], windows[sl], rgb=False)
        _, d_prev, _ = crops.r.render_tiles(crops.key, T_prev[sl], windows[sl], rgb=False)
        for j, i in enumerate(range(sl.start, sl.stop)):
            X[i] = features(d_obs[j], d_prev[j], T_prev[i, 2, 3], idx)
    return X, encode_labels(dt_true, rv_true, dt_m, dr_rad)


def forest_arrays(forest) -> dict:
    """A fitted scikit-learn ``RandomForestRegressor`` as the arrays of the saved format."""
    parts, roots, offset = [], [], 0
    for est in forest.estimators_:
        t = est.tree_
        n = t.node_count
        leaf = t.children_left < 0
        parts.append((np.where(leaf, -1, t.children_left + offset), np.where(leaf, -1, t.children_right + offset),
                      np.where(leaf, 0, t.feature), t.threshold, t.value[:, :, 0]))
        roots.append(offset)
        offset += n
    cols = list(zip(*parts))
    return {"left": np.concatenate(cols[0]).astype(np.int32), "right": np.concatenate(cols[1]).astype(np.int32),
            "feature": np.concatenate(cols[2]).astype(np.int32), "threshold": np.concatenate(cols[3]).astype(np.float64),
            "value": np.concatenate(cols[4]).astype(np.float64), "roots": np.array(roots, np.int64)}


def predict_forest(arrays: dict, X) -> np.ndarray:
    """Mean over trees of the leaf values reached by each row of ``X`` (n, features) -> (n, 6)."""
    X = np.asarray(X, dtype=np.float32)
    left, right, feat, thr, val = (arrays[k] for k in ("left", "right", "feature", "threshold", "value"))
    rows = np.arange(len(X))
    out = np.zeros((len(X), val.shape[1]))
    for root in arrays["roots"]:
        node = np.full(len(X), root, np.int64)
        inner = left[node] >= 0
        while inner.any():
            n = node[inner]
            go_left = X[rows[inner], feat[n]] <= thr[n]
            node[inner] = np.where(go_left, left[n], right[n])
            inner = left[node] >= 0
        out += val[node]
    return out / len(arrays["roots"])


def train_forest(out_dir, mesh_path, width_m: float, grid: int = 20, crop_px: int = 48, margin: float = 0.1,
                 dt_m: float = 0.02, dr_deg: float = 10.0, n_train: int = 3000, n_trees: int = 40, seed: int = 0,
                 threads: int = 1) -> dict:
    """The ``train_forest`` job: fit the forest of one object on ``n_train`` synthetic
    perturbations and save it to ``out_dir`` (atomically). Returns its ``model.json``."""
    from sklearn.ensemble import RandomForestRegressor

    crops = ModelCrops(mesh_key(mesh_path), mesh_path, width_m, margin, crop_px)
    idx = lattice(grid, crop_px)
    dr_rad = float(np.deg2rad(dr_deg))
    X, Y = training_set(crops, idx, int(n_train), float(dt_m), dr_rad, np.random.default_rng(seed))
    forest = RandomForestRegressor(n_estimators=n_trees, min_samples_leaf=3, max_features=0.3, random_state=seed,
                                   n_jobs=threads).fit(X, Y)
    arrays = forest_arrays(forest)
    meta = {"format": "sixdof-forest", "format_version": 1, "grid": int(grid), "crop_px": int(crop_px),
            "margin": float(margin), "width_m": float(width_m), "dt_m": float(dt_m), "dr_deg": float(dr_deg),
            "n_train": int(n_train), "trees": int(n_trees), "seed": int(seed), "features": int(X.shape[1]),
            "nodes": int(len(arrays["left"])), "train_mse": float(np.mean((predict_forest(arrays, X) - Y) ** 2))}
    with atomic.atomic_path(out_dir) as tmp:
        Path(tmp).mkdir(parents=True)
        with open(Path(tmp) / FOREST_FILE, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        atomic.write_text(Path(tmp) / META_FILE, json.dumps(meta, indent=2) + "\n")
    return meta


def run_forest_job(settings: dict, mesh_path, info_json, out_dir, seed: int, threads: int = 1) -> dict:
    """The ``train_forest`` job: :func:`train_forest` with the ``evaluate.tan2015`` settings
    (:func:`sixdof.plan.forest_settings`; Dt in mm there) and the object's width from its
    ``model_info.json``."""
    c = settings
    return train_forest(out_dir, mesh_path, read_json(info_json)["width_m"], grid=c["grid"], crop_px=c["crop_px"],
                        dt_m=float(mm_to_m(c["dt_mm"])), dr_deg=c["dr_deg"], n_train=c["n_train"], n_trees=c["n_trees"],
                        seed=seed, threads=threads)


def load_forest(model_dir) -> tuple[dict, dict]:
    """``(arrays, meta)`` of a saved forest; ``ValueError`` naming the file when it is not one."""
    model_dir = Path(model_dir)
    meta = read_json(model_dir / META_FILE, what="forest description")
    if meta.get("format") != "sixdof-forest":
        raise ValueError(f"{model_dir / META_FILE}: not a saved forest (format {meta.get('format')!r})")
    try:
        with np.load(model_dir / FOREST_FILE, allow_pickle=False) as z:
            arrays = {k: z[k] for k in ("left", "right", "feature", "threshold", "value", "roots")}
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f"{model_dir / FOREST_FILE}: not a readable forest ({exc})") from None
    n = len(arrays["left"])
    if not (len(arrays["right"]) == len(arrays["feature"]) == len(arrays["threshold"]) == len(arrays["value"]) == n) \
            or arrays["value"].shape[1:] != (6,) or arrays["feature"].max(initial=0) >= meta["features"] \
            or max(arrays["left"].max(initial=-1), arrays["right"].max(initial=-1)) >= n:
        raise ValueError(f"{model_dir / FOREST_FILE}: inconsistent forest arrays")
    return arrays, meta


class RandomForestTracker(Tracker):
    """The Tan et al. 2015 tracker with a saved forest (:func:`train_forest`, module docstring)."""

    name = "tan2015"

    def __init__(self, model_dir, mesh_path, width_m: float, iterations: int = 2):
        self.forest, self.meta = load_forest(model_dir)
        m = self.meta
        self.crops = ModelCrops(mesh_key(mesh_path), mesh_path, width_m, m["margin"], m["crop_px"])
        self.grid = lattice(m["grid"], m["crop_px"])
        self.iterations, self.dt_m, self.dr_rad = int(iterations), m["dt_m"], float(np.deg2rad(m["dr_deg"]))

    def metadata(self) -> dict:
        return {**super().metadata(), "trees": self.meta["trees"], "features": self.meta["features"],
                "dt_m": self.dt_m, "iterations": self.iterations}

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def track(self, frame):
        pose = self.pose
        for _ in range(self.iterations):
            if not self.crops.observable(pose):
                break
            win, crop, _, dep, _ = self.crops.render(pose, frame.intrinsics, rgb=False)
            _, d_obs = self.crops.observed(frame, win)
            y = predict_forest(self.forest, features(d_obs, dep, pose[2, 3], self.grid)[None])[0]
            dt, rv = decode_labels(y, self.dt_m, self.dr_rad)
            pose = apply_pose_change(pose, dt, rv)
        self.pose = pose
        return pose.copy()
