"""The temporal random-forest tracker after Tan, Tombari, Ilic and Navab (ICCV 2015), and its
forest as a model of the run: trained once per object by its own rule (``train_forest``), saved
as plain arrays (no pickle) and loaded by the tracking jobs like the deep models.

The tracker regresses the pose change from depth differences at points on the model's visible
surface. Features, for a previous pose P and its crop window, with depths relative to P's origin
(:func:`sixdof.synth.relative_depth`: :math:`z - z_P`, missing pixels far): on a ``grid`` x
``grid`` lattice of crop pixels, where the model rendered at P is visible (points of its visible
surface), :math:`f_k = \\mathrm{clip}(D_{obs} - D_P, \\pm 5\\,\\mathrm{cm})`, the observed depth
minus the model's; and where the render is empty, :math:`g_k = \\mathrm{clip}(D_{obs}, \\pm
5\\,\\mathrm{cm})`, the observation relative to the object's depth (the object, or the surface it
stands on, showing where the model is not). Missing observations are ``+5 cm``.

Training data: the object's synthetic pair store (:mod:`sixdof.synth`, the deep models' data),
whose image A is the render at P and image B the observation at the true pose, with the
captures' backgrounds (the supporting surface near the object's depth included), Kinect holes,
hands and noise. A forest fitted on renders of the object alone never sees a surface near the
object's depth off its silhouette, and on the captures it then moves a still object by 8-30 mm
on its first frame (docs/tracking.md). Targets: the stored pose change from P to the true pose,
scaled by the store's Dt and Dr (:func:`sixdof.synth.encode_labels`). Tracking applies
``iterations`` predictions per frame, rendering the mesh the pairs were drawn from.

Saved forest (``model_dir/forest.npz``, read with ``allow_pickle=False``): every tree's nodes
concatenated, ``left``, ``right`` (absolute node indices, -1 at a leaf), ``feature``,
``threshold`` and ``value`` (n_nodes, 6), with ``roots`` (the first node of each tree). The
prediction is the mean over trees of the leaf reached by going left where
:math:`x_{feature} \\le threshold` (scikit-learn's rule; :func:`predict_forest`).
``model_dir/model.json`` holds the feature and label settings and the pair store's provenance.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import atomic
from ..formats import read_json
from ..geometry import apply_pose_change
from ..synth import FAR_M, decode_labels, encode_labels, open_pairs, relative_depth
from .base import Tracker
from .render_compare import ModelCrops, mesh_key

CLIP_M = 0.05
FOREST_FILE, META_FILE = "forest.npz", "model.json"
FORMAT_VERSION = 2  # 2: trained on the pair store, depths relative to the previous pose


def lattice(grid: int, crop_px: int) -> np.ndarray:
    """Crop pixel indices of the ``grid`` x ``grid`` feature lattice (cell centres)."""
    return np.floor((np.arange(grid) + 0.5) * crop_px / grid).astype(int)


def features(rel_obs_m, rel_render_m, idx) -> np.ndarray:
    """The feature vectors (module docstring) of crops: observed and rendered depth relative to
    the previous pose's origin (m, missing = ``FAR_M`` or more), ``(..., S, S)`` each ->
    ``(..., 2 * len(idx)**2)`` float32."""
    d = np.asarray(rel_obs_m)[..., idx[:, None], idx[None, :]].astype(np.float32)  # the lattice only
    r = np.asarray(rel_render_m)[..., idx[:, None], idx[None, :]].astype(np.float32)
    on, seen = r < FAR_M, d < FAR_M
    f = np.where(on & seen, np.clip(d - r, -CLIP_M, CLIP_M), CLIP_M)
    g = np.where(~on & seen, np.clip(d, -CLIP_M, CLIP_M), CLIP_M)
    lead = d.shape[:-2]
    return np.concatenate([f.reshape(lead + (-1,)), g.reshape(lead + (-1,))], axis=-1).astype(np.float32)


def training_set(pairs, idx, n: int, block: int = 1024):
    """``(X, Y, spec)``: features and labels of the first ``n`` pairs of an open pair store
    (:func:`sixdof.synth.open_pairs`), read ``block`` pairs at a time; labels are the stored
    pose changes scaled by the store's Dt and Dr (``spec``, its :class:`~sixdof.synth.PairSpec`
    fields)."""
    spec = pairs.attrs["spec"]
    X = np.empty((n, 2 * len(idx) ** 2), np.float32)
    delta = np.empty((n, 6), np.float32)
    for s in range(0, n, block):
        sl = slice(s, min(n, s + block))
        X[sl] = features(pairs["depth_b"][sl], pairs["depth_a"][sl], idx)
        delta[sl] = pairs["delta"][sl]
    return X, encode_labels(delta[:, :3], delta[:, 3:], spec["dt_m"], np.deg2rad(spec["dr_deg"])), spec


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


def train_forest(out_dir, pairs_path, grid: int = 20, n_train: int = 3000, n_trees: int = 40, seed: int = 0,
                 threads: int = 1) -> dict:
    """The ``train_forest`` job: fit the forest of one object on the first ``n_train`` pairs of
    its pair store ``pairs_path`` (all of them if it holds fewer) and save it to ``out_dir``
    (atomically). Returns its ``model.json``."""
    from sklearn.ensemble import RandomForestRegressor

    pairs = open_pairs(pairs_path)
    n = min(int(n_train), int(pairs.attrs["n_pairs"]))
    S = int(pairs.attrs["spec"]["crop_px"])
    X, Y, spec = training_set(pairs, lattice(grid, S), n)
    forest = RandomForestRegressor(n_estimators=n_trees, min_samples_leaf=3, max_features=0.3, random_state=seed,
                                   n_jobs=threads).fit(X, Y)
    arrays = forest_arrays(forest)
    meta = {"format": "sixdof-forest", "format_version": FORMAT_VERSION, "grid": int(grid), "crop_px": S,
            "margin": float(spec["margin"]), "width_m": float(pairs.attrs["width_m"]), "dt_m": float(spec["dt_m"]),
            "dr_deg": float(spec["dr_deg"]), "sampler": spec["sampler"], "pairs": str(pairs_path),
            "pairs_seed": int(pairs.attrs["seed"]), "n_train": n, "trees": int(n_trees), "seed": int(seed),
            "features": int(X.shape[1]), "nodes": int(len(arrays["left"])),
            "train_mse": float(np.mean((predict_forest(arrays, X) - Y) ** 2))}
    with atomic.atomic_path(out_dir) as tmp:
        Path(tmp).mkdir(parents=True)
        with open(Path(tmp) / FOREST_FILE, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        atomic.write_text(Path(tmp) / META_FILE, json.dumps(meta, indent=2) + "\n")
    return meta


def run_forest_job(settings: dict, pairs_path, out_dir, seed: int, threads: int = 1) -> dict:
    """The ``train_forest`` job: :func:`train_forest` with the ``evaluate.tan2015`` settings
    (:func:`sixdof.plan.forest_settings`; their sampler, Dt and Dr chose ``pairs_path``,
    :func:`sixdof.plan.forest_dataset`)."""
    c = settings
    return train_forest(out_dir, pairs_path, grid=c["grid"], n_train=c["n_train"], n_trees=c["n_trees"], seed=seed,
                        threads=threads)


def load_forest(model_dir) -> tuple[dict, dict]:
    """``(arrays, meta)`` of a saved forest; ``ValueError`` naming the file when it is not one."""
    model_dir = Path(model_dir)
    meta = read_json(model_dir / META_FILE, what="forest description")
    if meta.get("format") != "sixdof-forest":
        raise ValueError(f"{model_dir / META_FILE}: not a saved forest (format {meta.get('format')!r})")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{model_dir / META_FILE}: forest format version {meta.get('format_version')}, expected "
                         f"{FORMAT_VERSION} (retrain it: rule train_forest)")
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
        # the forest learned from renders of the mesh its pairs were drawn from
        self.crops = ModelCrops(mesh_key(mesh_path), mesh_path, width_m, m["margin"], m["crop_px"], pair_mesh=True)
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
            x = features(relative_depth(d_obs, pose[2, 3]), relative_depth(dep, pose[2, 3]), self.grid)
            y = predict_forest(self.forest, x[None])[0]
            dt, rv = decode_labels(y, self.dt_m, self.dr_rad)
            pose = apply_pose_change(pose, dt, rv)
        self.pose = pose
        return pose.copy()
