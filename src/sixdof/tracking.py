"""The tracker interface, the paper's evaluation protocols, and the sanity trackers.

A tracker is a class with a ``name``, ``reset(frame, pose)`` and ``track(frame) -> pose``
(:class:`Tracker`); poses are object-to-colour-camera 4x4 matrices in metres, OpenCV frame
(docs/conventions.md). :func:`load_tracker` accepts ``"module:Class"``, so a user's tracker
enters every table by naming it in the config.

Protocols (:func:`run_protocol`), after Garon et al. 2018 and the authors' evaluation code:

- ``no_reset`` (stability): the tracker starts at the ground truth of the first frame and is
  never reset;
- ``reset`` (occlusion, interaction): reset to the ground truth every ``reset_every`` (15) frames;
- ``failures`` (interaction "free-hard"): a failure is an error over ``fail_t_m`` (3 cm) or
  ``fail_r_deg`` (20 degrees) on more than ``fail_frames`` (7) consecutive frames; the next
  frame is a reset to the ground truth, and failures are counted.

A reset happens only on a frame whose ground truth is valid (the next valid one otherwise); the
frame of a reset reports the ground-truth pose (the authors' evaluation drops those frames).
"""
from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

import numpy as np

from .camera import Intrinsics
from .geometry import mm_to_m
from .metrics import lost_frames, rotation_error_deg, rotation_error_rad, translation_error_m

PROTOCOLS = ("no_reset", "reset", "failures")


@dataclass
class Frame:
    """One RGB-D frame as a tracker sees it: colour (H, W, 3) uint8, depth registered to it
    (H, W) float32 metres (0 = missing), the colour camera's intrinsics."""

    index: int
    rgb: np.ndarray
    depth_m: np.ndarray
    intrinsics: Intrinsics
    timestamp_s: float


class Tracker:
    """Base class of trackers. Subclasses set ``name`` and implement :meth:`reset` and
    :meth:`track`; :meth:`metadata` describes the tracker in the result files."""

    name = "tracker"
    uses_ground_truth = False  # only the sanity tracker may look at the answers
    uses_images = True  # False: the runner does not decode the frames' colour and depth

    def metadata(self) -> dict:
        return {"name": self.name, "class": f"{type(self).__module__}:{type(self).__qualname__}"}

    def reset(self, frame: Frame, pose: np.ndarray) -> None:
        raise NotImplementedError

    def track(self, frame: Frame) -> np.ndarray:
        raise NotImplementedError


class StaticTracker(Tracker):
    """Never moves: reports the pose it was last reset to."""

    name = "static"
    uses_images = False

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def track(self, frame):
        return self.pose.copy()


class GroundTruthTracker(Tracker):
    """Reports the ground truth (given by the runner): every error it scores must be zero."""

    name = "ground_truth"
    uses_ground_truth = True
    uses_images = False

    def reset(self, frame, pose):
        pass

    def track(self, frame):
        return np.array(self.ground_truth[frame.index], dtype=np.float64)


BUILTIN = {"static": StaticTracker, "ground_truth": GroundTruthTracker}


def load_tracker(spec: str, **kwargs) -> Tracker:
    """A tracker from a built-in name or ``"package.module:ClassName"``; ``kwargs`` go to its
    constructor. Raises ``ValueError`` naming what could not be found."""
    if spec in BUILTIN:
        return BUILTIN[spec](**kwargs)
    module, sep, cls = spec.partition(":")
    if not sep or not module or not cls:
        raise ValueError(f"tracker {spec!r}: expected a built-in name {sorted(BUILTIN)} or 'module:Class'")
    try:
        obj = getattr(importlib.import_module(module), cls)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"tracker {spec!r}: cannot load it ({exc})") from None
    if not (isinstance(obj, type) and issubclass(obj, Tracker)):
        raise ValueError(f"tracker {spec!r} is not a sixdof.tracking.Tracker subclass")
    return obj(**kwargs)


def protocol_for(scenario: str, params: dict) -> str:
    """The paper's protocol of a sequence: stability -> ``no_reset``; occlusion and interaction
    -> ``reset``; the interaction "hard" (free-hard) sequences -> ``failures``."""
    if scenario == "stability":
        return "no_reset"
    if scenario == "interaction" and params.get("motion") == "hard":
        return "failures"
    return "reset"


def sequence_frames(seq, images: bool = True):
    """Frames of a packaged sequence (:func:`sixdof.sequences.open_sequence`), in order;
    ``images=False`` leaves ``rgb`` and ``depth_m`` as None (nothing decoded). Images are read a
    shard at a time (``frames_per_shard`` frames), a third of the cost of frame by frame."""
    n, block = len(seq), max(1, int(seq.attrs.get("frames_per_shard", 1)))
    for start in range(0, n, block):
        stop = min(n, start + block)
        rgb = seq.rgb(slice(start, stop)) if images else None
        depth = seq.depth_m(slice(start, stop)) if images else None
        for i in range(start, stop):
            yield Frame(i, rgb[i - start] if images else None, depth[i - start] if images else None,
                        seq.intrinsics, float(seq.timestamps[i]))


def run_protocol(tracker: Tracker, frames, gt_poses, gt_valid, protocol: str, reset_every: int = 15,
                 fail_t_m: float = 0.03, fail_r_deg: float = 20.0, fail_frames: int = 7) -> dict:
    """Run ``tracker`` over ``frames`` under ``protocol``; returns per-frame arrays:
    ``pose`` (N, 4, 4) predictions (NaN before the first valid ground truth), ``reset`` (bool),
    ``failure`` (bool, the frame a failure was declared), ``time_s`` (tracker time per frame)."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; choose one of {PROTOCOLS}")
    gt_poses = np.asarray(gt_poses, dtype=np.float64)
    gt_valid = np.asarray(gt_valid, dtype=bool)
    n = len(gt_poses)
    if tracker.uses_ground_truth:
        tracker.ground_truth = gt_poses
    pose = np.full((n, 4, 4), np.nan)
    reset = np.zeros(n, bool)
    failure = np.zeros(n, bool)
    time_s = np.zeros(n)
    started, due, since_reset, bad_run = False, True, 0, 0
    for frame in frames:
        i = frame.index
        if protocol == "reset" and since_reset >= reset_every:
            due = True
        if due and gt_valid[i]:
            t0 = time.perf_counter()
            tracker.reset(frame, gt_poses[i].copy())
            time_s[i] = time.perf_counter() - t0
            pose[i], reset[i] = gt_poses[i], True
            started, due, since_reset, bad_run = True, False, 1, 0
            continue
        if not started:
            continue
        t0 = time.perf_counter()
        p = np.asarray(tracker.track(frame), dtype=np.float64)
        time_s[i] = time.perf_counter() - t0
        if p.shape != (4, 4) or not np.isfinite(p).all():
            raise ValueError(f"tracker {tracker.name!r} returned an invalid pose at frame {i}: shape {p.shape}")
        pose[i] = p
        since_reset += 1
        if protocol == "failures" and gt_valid[i]:
            lost = (translation_error_m(p, gt_poses[i]) > fail_t_m) or (rotation_error_deg(p, gt_poses[i]) > fail_r_deg)
            bad_run = bad_run + 1 if lost else 0
            if bad_run > fail_frames:
                failure[i], due = True, True
    return {"pose": pose, "reset": reset, "failure": failure, "time_s": time_s}


# ------------------------------------------------------------------ render-and-compare trackers
def _crop_renderer():
    """The process's renderer; a tracking process makes it without MSAA, as the pair generator,
    and rasterises its one small crop at a time in the calling thread."""
    from . import render

    return render._RENDERER if render._RENDERER is not None else render.get_renderer(msaa=False, raster_threads=0)


class _ModelCrops:
    """The object's mesh in the renderer and the crops around a pose, as the training pairs make
    them (:mod:`sixdof.synth`): one home for the crop convention of trackers and training."""

    def __init__(self, key: str, mesh_path, width_m: float, margin: float, crop_px: int, pair_mesh: bool = False):
        from .meshes import crop_mesh, load_mesh

        self.r = _crop_renderer()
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
        from .camera import object_crop_window

        return object_crop_window(pose[:3, 3], self.width_m * (1.0 + self.margin), intr)

    def render(self, pose, intr: Intrinsics, rgb: bool = True):
        """``(window, crop intrinsics, albedo or None, depth m, mask)`` of the render at ``pose``;
        ``rgb=False`` renders depth only."""
        win = self.window(pose, intr)
        crop = intr.cropped(*win, self.S)
        alb, dep, msk = self.r.render_tiles(self.key, pose[None], [crop], rgb=rgb)
        return win, crop, None if alb is None else alb[0], dep[0], msk[0]

    def observed(self, frame: Frame, win):
        """The observed colour and depth (m) in a window (nearest neighbour, zeros outside)."""
        from .camera import crop_image

        return crop_image(frame.rgb, win, self.S), crop_image(frame.depth_m, win, self.S)


class DeepTracker(Tracker):
    """Garon et al. 2018's tracker with a trained model (:func:`sixdof.training.load_model`): per
    frame, ``iterations`` times: render at the current estimate, crop the observation with the
    same window, normalise both, predict the pose change, apply it
    (:func:`sixdof.geometry.apply_pose_change`)."""

    def __init__(self, model_dir, mesh_path, width_m: float, iterations: int = 3, device: str = "cpu", name: str | None = None):
        from .networks import for_inference
        from .training import load_model

        net, self.meta = load_model(model_dir, device)
        self.net = for_inference(net)
        self.device, self.iterations = device, int(iterations)
        self.name = name or f"deep:{model_dir}"
        self.crops = _ModelCrops(_mesh_key(mesh_path), mesh_path, width_m, self.meta["margin"], self.meta["crop_px"],
                                 pair_mesh=True)

    def metadata(self) -> dict:
        return {**super().metadata(), "model": self.meta["network"], "objects": self.meta["objects"],
                "dt_m": self.meta["dt_m"], "dr_deg": self.meta["dr_deg"], "iterations": self.iterations}

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def inputs(self, frame: Frame, pose):
        """The two network inputs at ``pose``: ``(rgb_a, depth_a, rgb_b, depth_b)`` as in a pair."""
        from .synth import DEFAULT_LIGHT, relative_depth, shade

        win, crop, alb, dep, _ = self.crops.render(pose, frame.intrinsics)
        rgb_b, d_b = self.crops.observed(frame, win)
        z = pose[2, 3]
        return (shade(alb, dep, crop, **DEFAULT_LIGHT, srgb=self.crops.srgb), relative_depth(dep, z), rgb_b,
                relative_depth(d_b, z))

    def tensors(self, a, da, b, db):
        """The network's two normalised inputs ``(x_pred, x_obs)`` for one pair of :meth:`inputs`."""
        from .training import to_tensors

        batch = {"rgb_a": a[None], "depth_a": da[None], "rgb_b": b[None], "depth_b": db[None],
                 "label": np.zeros((1, 6), np.float32), "dropout": np.zeros(1, np.uint8)}
        xa, xb, _ = to_tensors(batch, self.meta["mean"], self.meta["std"], self.device)
        return xa, xb

    def track(self, frame):
        import torch

        from .geometry import apply_pose_change
        from .synth import decode_labels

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
        self.crops = _ModelCrops(_mesh_key(mesh_path), mesh_path, width_m, margin, crop_px)
        self.max_dist_m, self.n_iter, self.min_points = max_dist_m, n_iter, min_points
        self.width_m = float(width_m)

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def track(self, frame):
        from .calibration import CalibrationError, icp_point_to_plane
        from .camera import depth_to_points
        from .geometry import inverse, transform_points
        from .synth import depth_normals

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


def _mesh_key(mesh_path) -> str:
    """The renderer key of a tracked mesh: ``track_<object folder>``."""
    from pathlib import Path

    return "track_" + (Path(mesh_path).parent.name or Path(mesh_path).stem)


# ------------------------------------------------------------------------ Tan et al. 2015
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

        self.crops = _ModelCrops(_mesh_key(mesh_path), mesh_path, width_m, margin, crop_px)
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
        from .geometry import apply_pose_change, pose_change_between
        from .synth import SYNTH_CAMERA, crop_windows, encode_labels, sample_pose_changes, sphere_poses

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
        from .geometry import apply_pose_change
        from .synth import decode_labels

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


# ------------------------------------------------------------------- building a tracker
def make_tracker(entry: dict, obj: str, mesh_path, width_m: float, eval_cfg: dict, model_dir=None,
                 seed: int = 0, threads: int = 1) -> Tracker:
    """The tracker of one :func:`sixdof.plan.tracker_plan` entry for object ``obj``."""
    kind = entry["kind"]
    if kind == "deep":
        from .training import select_device

        return DeepTracker(model_dir, mesh_path, width_m, iterations=eval_cfg["iterations"],
                           device=select_device(eval_cfg["device"]), name=entry["name"])
    if kind == "icp":
        c = eval_cfg["icp"]
        return ICPTracker(mesh_path, width_m, crop_px=c["crop_px"], max_dist_m=mm_to_m(c["max_dist_mm"]),
                          n_iter=c["n_iter"])
    if kind == "tan2015":
        c = eval_cfg["tan2015"]
        return RandomForestTracker(mesh_path, width_m, grid=c["grid"], crop_px=c["crop_px"], iterations=c["iterations"],
                                   dt_m=mm_to_m(c["dt_mm"]), dr_deg=c["dr_deg"], n_train=c["n_train"],
                                   n_trees=c["n_trees"], seed=seed, threads=threads)
    if kind in BUILTIN:
        return BUILTIN[kind]()
    if kind == "custom":
        return load_tracker(entry["cls"], **entry["kwargs"])
    raise ValueError(f"tracker {entry.get('name')!r}: kind {kind!r} does not run here")


def track_sequences(tracker: Tracker, stores, out_paths, eval_cfg: dict, log=None) -> list:
    """Run ``tracker`` on each sequence store under the paper's protocol of its scenario
    (:func:`protocol_for`), against the store's ground truth, and write one prediction file per
    store (:func:`write_predictions`). Returns per-sequence summaries (frames, ms per frame,
    failures)."""
    from .scenarios import parse_sequence
    from .sequences import open_sequence

    f = eval_cfg["failure"]
    summaries = []
    for store, out in zip(stores, out_paths):
        seq = open_sequence(store)
        sp = parse_sequence(seq.name)
        protocol = protocol_for(sp["scenario"], sp["params"])
        res = run_protocol(tracker, sequence_frames(seq, tracker.uses_images), seq.poses, seq.valid, protocol,
                           reset_every=eval_cfg["reset_every"], fail_t_m=mm_to_m(f["t_mm"]),
                           fail_r_deg=f["r_deg"], fail_frames=f["frames"])
        meta = {**tracker.metadata(), "protocol": protocol, "object": seq.object, "sequence": seq.name}
        write_predictions(out, res, seq.timestamps, meta)
        tracked = ~res["reset"] & np.isfinite(res["pose"][:, 0, 0])
        ms = 1000.0 * float(np.median(res["time_s"][tracked])) if tracked.any() else float("nan")
        summaries.append({"sequence": seq.name, "protocol": protocol, "frames": len(seq), "ms_per_frame": ms,
                          "failures": int(res["failure"].sum())})
        if log is not None:
            log.info("%s/%s: %s, %d frames, %.1f ms per frame, %d failures", seq.object, seq.name, protocol,
                     len(seq), ms, summaries[-1]["failures"])
    return summaries


def count_failures(pred, gt, gt_valid, reset, fail_t_m: float = 0.03, fail_r_deg: float = 20.0,
                   fail_frames: int = 7) -> np.ndarray:
    """The failure flags of predictions made elsewhere (:func:`import_release_predictions`): a
    failure is declared on the frame that makes a run of lost frames (error over ``fail_t_m`` or
    ``fail_r_deg``, valid ground truth) longer than ``fail_frames``; a reset ends the run, as
    in :func:`run_protocol`, and so does a failure (the protocol's reset frame follows it, even
    where the file does not show it). A frame the tracker reported lost (a NaN pose,
    :func:`sixdof.metrics.lost_frames`) is a lost frame."""
    pred, gt = np.asarray(pred, np.float64), np.asarray(gt, np.float64)
    known = np.isfinite(pred.reshape(len(pred), -1)).all(axis=1)
    reported_lost = lost_frames(pred, gt_valid)
    scored = np.asarray(gt_valid, bool) & (known | reported_lost)
    lost = reported_lost.copy()
    k = scored & known
    lost[k] = (translation_error_m(pred[k], gt[k]) > fail_t_m) | (rotation_error_deg(pred[k], gt[k]) > fail_r_deg)
    failure = np.zeros(len(pred), bool)
    run = 0
    for i in range(len(pred)):  # the run length carries state: a short loop over booleans
        if reset[i]:
            run = 0
            continue
        if not scored[i]:
            continue
        run = run + 1 if lost[i] else 0
        if run == fail_frames + 1:
            failure[i] = True
            run = -1  # the protocol resets the next frame: a tracker still lost fails again 8 frames on
    return failure


def import_release_predictions(csv_path, seq, eval_cfg: dict) -> dict:
    """A :func:`run_protocol`-like result from a release ``prediction_pose.csv`` (row-major 4x4,
    metres, OpenGL camera frame, one row per frame of the sequence ``seq``; a NaN row is a lost
    frame, scored as such by :mod:`sixdof.metrics`). The frames that
    equal the ground truth to 1e-6 m and 1e-6 rad are the resets (the authors' evaluation drops
    them the same way); failures are counted by :func:`count_failures`; times are unknown (NaN)."""
    from .exchange import ExchangeFormatError, read_pose_csv
    from .geometry import is_pose, opengl_to_opencv

    gl = read_pose_csv(csv_path)
    if len(gl) != len(seq):
        raise ExchangeFormatError(f"{csv_path}: {len(gl)} poses for a sequence of {len(seq)} frames ({seq.path})")
    finite = np.isfinite(gl).all(axis=(1, 2))  # the others are lost frames (read_pose_csv)
    for i in np.nonzero(finite)[0]:
        if not is_pose(gl[i], atol=1e-4):
            raise ExchangeFormatError(f"{csv_path}: pose of frame {i} (data row {i + 1}) is not a rigid transform "
                                      f"(row-major 4x4, metres, expected)")
    pose = np.full_like(gl, np.nan)
    pose[finite] = opengl_to_opencv(gl[finite])
    ok = finite & seq.valid
    reset = np.zeros(len(seq), bool)
    reset[ok] = (translation_error_m(pose[ok], seq.poses[ok]) < 1e-6) & \
                (rotation_error_rad(pose[ok], seq.poses[ok]) < 1e-6)
    f = eval_cfg["failure"]
    failure = count_failures(pose, seq.poses, seq.valid, reset, mm_to_m(f["t_mm"]), f["r_deg"], f["frames"])
    return {"pose": pose, "reset": reset, "failure": failure, "time_s": np.full(len(seq), np.nan)}


# ------------------------------------------------------------------------ prediction files
def write_predictions(path, result: dict, timestamps_s, metadata: dict) -> None:
    """One sequence's predictions (:func:`run_protocol` result) as a parquet table in the layout
    of the ground-truth tables (:func:`sixdof.ground_truth.poses_table`: ``frame``, ``t_kinect_s``,
    ``valid`` = a prediction exists, ``T00..T33``) plus ``reset``, ``failure``, ``time_s``; the
    tracker's ``metadata`` goes in the file's key-value metadata. Written atomically."""
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    from . import atomic
    from .ground_truth import poses_table

    pose = np.asarray(result["pose"], dtype=np.float64)
    df = poses_table(timestamps_s, pose, np.isfinite(pose[:, 0, 0]))
    for k in ("reset", "failure", "time_s"):
        df[k] = np.asarray(result[k])
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"sixdof_tracker": json.dumps(metadata).encode()})
    with atomic.atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def read_predictions(path):
    """``(result dict as from run_protocol, metadata)`` of a prediction file; ``ValueError`` naming
    the file when it is not one."""
    import json

    import pyarrow.parquet as pq

    from .ground_truth import read_poses

    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises several types for a missing or broken file
        raise ValueError(f"{path}: not a readable prediction file ({type(exc).__name__}: {exc})") from None
    missing = [c for c in ("reset", "failure", "time_s") if c not in table.column_names]
    if missing:
        raise ValueError(f"{path}: not a prediction file (missing columns {missing})")
    _, _, pose, _ = read_poses(path)
    df = table.to_pandas()
    meta = json.loads((table.schema.metadata or {}).get(b"sixdof_tracker", b"{}"))
    return {"pose": pose, "reset": df["reset"].to_numpy(bool), "failure": df["failure"].to_numpy(bool),
            "time_s": df["time_s"].to_numpy(np.float64)}, meta


# ------------------------------------------------------------------------ workflow jobs
def run_track_job(entry: dict, obj: str, stores, out_paths, mesh_path, info_json, eval_cfg: dict,
                  model_dirs=(), seed: int = 0, threads: int = 1, log=None) -> list:
    """The ``track`` job: build the tracker of ``entry`` for ``obj`` and run it on its sequences."""
    import torch

    from .formats import read_json

    torch.set_num_threads(threads)
    width_m = read_json(info_json)["width_m"]
    tracker = make_tracker(entry, obj, mesh_path, width_m, eval_cfg, model_dir=model_dirs[0] if model_dirs else None,
                           seed=seed, threads=threads)
    return track_sequences(tracker, stores, out_paths, eval_cfg, log=log)


def run_import_job(entry: dict, stores, csv_paths, out_paths, eval_cfg: dict, log=None) -> None:
    """The ``import_predictions`` job: release ``prediction_pose.csv`` files -> prediction files."""
    from .sequences import open_sequence

    for store, csv_path, out in zip(stores, csv_paths, out_paths):
        seq = open_sequence(store)
        res = import_release_predictions(csv_path, seq, eval_cfg)
        meta = {"name": entry["name"], "class": "external", "source": str(csv_path), "object": seq.object,
                "sequence": seq.name}
        write_predictions(out, res, seq.timestamps, meta)
        if log is not None:
            log.info("%s: %d frames, %d resets, %d failures", csv_path, len(seq), int(res["reset"].sum()),
                     int(res["failure"].sum()))


def export_release_predictions(pred_paths, out_dir) -> None:
    """Prediction files -> ``out_dir/<object>_<sequence>/prediction_pose.csv`` (the release's
    evaluation input: row-major 4x4, metres, OpenGL camera frame). Frames without a prediction
    (before the first valid ground truth) are written as NaN rows. Written atomically."""
    from pathlib import Path

    from . import atomic
    from .exchange import write_pose_csv
    from .geometry import opencv_to_opengl

    with atomic.atomic_path(out_dir) as tmp:
        Path(tmp).mkdir(parents=True)
        for p in pred_paths:
            res, meta = read_predictions(p)
            pose = res["pose"]
            gl = np.full_like(pose, np.nan)
            ok = np.isfinite(pose[:, 0, 0])
            gl[ok] = opencv_to_opengl(pose[ok])
            d = Path(tmp) / f"{meta['object']}_{meta['sequence']}"
            d.mkdir()
            write_pose_csv(d / "prediction_pose.csv", gl)
