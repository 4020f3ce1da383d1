"""The tracker interface and the sanity trackers.

A tracker is a class with a ``name``, ``reset(frame, pose)`` and ``track(frame) -> pose``
(:class:`Tracker`); poses are object-to-colour-camera 4x4 matrices in metres, OpenCV frame
(docs/conventions.md). :func:`load_tracker` accepts ``"module:Class"``, so a user's tracker
enters every table by naming it in the config (docs/tracking.md).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass

import numpy as np

from ..camera import Intrinsics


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

    def stats(self) -> dict:
        """Counters of the tracker's own decisions since it was made (name -> int), for the job's
        log and the prediction files; none by default."""
        return {}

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
        raise ValueError(f"tracker {spec!r} is not a sixdof.trackers.Tracker subclass")
    return obj(**kwargs)
