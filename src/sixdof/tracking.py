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
from .metrics import rotation_error_deg, translation_error_m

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

    def metadata(self) -> dict:
        return {"name": self.name, "class": f"{type(self).__module__}:{type(self).__qualname__}"}

    def reset(self, frame: Frame, pose: np.ndarray) -> None:
        raise NotImplementedError

    def track(self, frame: Frame) -> np.ndarray:
        raise NotImplementedError


class StaticTracker(Tracker):
    """Never moves: reports the pose it was last reset to."""

    name = "static"

    def reset(self, frame, pose):
        self.pose = np.array(pose, dtype=np.float64)

    def track(self, frame):
        return self.pose.copy()


class GroundTruthTracker(Tracker):
    """Reports the ground truth (given by the runner): every error it scores must be zero."""

    name = "ground_truth"
    uses_ground_truth = True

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


def sequence_frames(seq):
    """Frames of a packaged sequence (:func:`sixdof.sequences.open_sequence`), in order."""
    for i in range(len(seq)):
        yield Frame(i, seq.rgb(i), seq.depth_m(i), seq.intrinsics, float(seq.timestamps[i]))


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
