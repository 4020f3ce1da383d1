"""Raw Kinect V2 recordings: the factory calibration, the timestamp file and the frame PNGs.
docs/raw_formats.md describes the layout of a session's ``kinect/`` folder::

    kinect/calibration.json      factory calibration (intrinsics, depth-to-colour extrinsics)
    kinect/timestamps.csv        stream,index,ticks   (one row per frame; 1 tick = 0.125 ms)
    kinect/color/000000.png      8-bit RGB colour frames
    kinect/depth/000000.png      16-bit depth in the depth camera, millimetres, 0 = no measurement

Colour and depth are separate streams with their own timestamps (not hardware-synchronised).
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from . import atomic
from .camera import Intrinsics
from .formats import read_json, read_text
from .geometry import is_pose
from .images import write_png

TICK_S = 0.000125  # Kinect V2 timestamps count 0.125 ms ticks
# Kinect V2 values used by the authors (REFERENCE.md): colour at 1920x1080, depth (libfreenect2).
COLOR_FULL = Intrinsics(1081.37, 1081.37, 959.5, 539.5, 1920, 1080)
DEPTH = Intrinsics(365.456, 365.456, 254.878, 205.395, 512, 424, (0.0905, -0.2682, 0.0, 0.0, 0.0951))
STREAMS = ("color", "depth")
MAX_BASELINE_M = 0.25  # depth-to-colour camera distance of an RGB-D sensor (Kinect V2: 0.052 m)


class KinectFormatError(ValueError):
    """A raw Kinect file that cannot be used; the message names the file."""


@dataclass(frozen=True)
class FactoryCalibration:
    color: Intrinsics
    depth: Intrinsics
    T_depth_to_color: np.ndarray   # metres
    tick_s: float = TICK_S

    def to_dict(self) -> dict:
        return {"color": self.color.to_dict(), "depth": self.depth.to_dict(),
                "T_depth_to_color": np.asarray(self.T_depth_to_color).tolist(),
                "depth_unit": "mm", "timestamp_tick_s": self.tick_s}


def write_calibration(path, calib: FactoryCalibration) -> Path:
    return atomic.write_json(path, calib.to_dict())


def read_calibration(path) -> FactoryCalibration:
    """The factory calibration, checked against ``schemas/kinect_calibration.schema.yaml`` and for
    what a schema cannot say: a principal point inside its image, a rigid ``T_depth_to_color``
    with a baseline under 0.25 m."""
    path = Path(path)
    d = read_json(path, "kinect_calibration", KinectFormatError, "factory calibration")
    color, depth = Intrinsics.from_dict(d["color"]), Intrinsics.from_dict(d["depth"])
    for name, intr in (("color", color), ("depth", depth)):
        problem = intr.principal_point_problem((f"{name}.cx", f"{name}.cy"))
        if problem:
            raise KinectFormatError(f"{path}: {problem}")
    T = np.array(d["T_depth_to_color"], dtype=np.float64)
    if not is_pose(T):
        raise KinectFormatError(f"{path}: key 'T_depth_to_color': not a rigid transform (rotation not orthonormal "
                                f"or last row not 0 0 0 1)")
    baseline = float(np.linalg.norm(T[:3, 3]))
    if baseline > MAX_BASELINE_M:
        raise KinectFormatError(f"{path}: key 'T_depth_to_color': baseline {baseline:.4g} m, expected under "
                                f"{MAX_BASELINE_M} m (metres, not millimetres; a Kinect V2 has 0.052 m)")
    return FactoryCalibration(color, depth, T, float(d.get("timestamp_tick_s", TICK_S)))


def write_timestamps(path, stamps: dict) -> Path:
    """``stamps``: stream -> (N,) integer ticks."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["stream", "index", "ticks"])
    for stream, ticks in stamps.items():
        for i, t in enumerate(np.asarray(ticks, dtype=np.int64)):
            w.writerow([stream, i, int(t)])
    return atomic.write_text(path, buf.getvalue())


def read_timestamps(path, tick_s: float = TICK_S) -> dict:
    """stream -> (N,) seconds on the Kinect clock; checks indices and strict monotonicity."""
    path = Path(path)
    rows = list(csv.reader(io.StringIO(read_text(path, KinectFormatError, "timestamp file"))))
    if not rows or rows[0] != ["stream", "index", "ticks"]:
        raise KinectFormatError(f"{path}: header must be 'stream,index,ticks'")
    out: dict = {}
    for ln, row in enumerate(rows[1:], start=2):
        if not row:  # a blank line
            continue
        if len(row) != 3:
            raise KinectFormatError(f"{path}, line {ln}: expected 3 cells, got {len(row)}")
        stream, idx, ticks = row
        if stream not in STREAMS:
            raise KinectFormatError(f"{path}, line {ln}: unknown stream {stream!r}")
        try:
            idx, ticks = int(idx), int(ticks)
        except ValueError:
            raise KinectFormatError(f"{path}, line {ln}: index and ticks must be integers") from None
        lst = out.setdefault(stream, [])
        if idx != len(lst):
            raise KinectFormatError(f"{path}, line {ln}: {stream} index {idx}, expected {len(lst)}")
        if lst and ticks <= lst[-1]:
            raise KinectFormatError(f"{path}, line {ln}: {stream} timestamps not increasing "
                                    f"({lst[-1]} then {ticks} ticks)")
        lst.append(ticks)
    for stream in STREAMS:
        if stream not in out:
            raise KinectFormatError(f"{path}: no {stream} rows (every recording has both streams, {', '.join(STREAMS)})")
    return {k: np.array(v, dtype=np.float64) * tick_s for k, v in out.items()}


def frame_path(session_dir, stream: str, index: int) -> Path:
    return Path(session_dir) / "kinect" / stream / f"{index:06d}.png"


def write_color(path, rgb: np.ndarray) -> None:
    write_png(path, rgb, compression=1)


def write_depth(path, depth_mm: np.ndarray) -> None:
    if depth_mm.dtype != np.uint16:
        raise TypeError(f"{path}: depth must be uint16 millimetres, got {depth_mm.dtype}")
    write_png(path, depth_mm, compression=1)


def read_color(path, shape=None) -> np.ndarray:
    """8-bit RGB frame (H, W, 3)."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise KinectFormatError(f"{path}: unreadable or missing colour PNG")
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        raise KinectFormatError(f"{path}: colour frame must be 8-bit RGB, got {img.dtype} {img.shape}")
    if shape is not None and img.shape[:2] != tuple(shape):
        raise KinectFormatError(f"{path}: colour frame is {img.shape[:2]}, calibration says {tuple(shape)}")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def read_depth(path, shape=None) -> np.ndarray:
    """16-bit depth frame (H, W) in millimetres."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise KinectFormatError(f"{path}: unreadable or missing depth PNG")
    if img.dtype != np.uint16 or img.ndim != 2:
        raise KinectFormatError(f"{path}: depth frame must be 16-bit single channel (mm), got {img.dtype} {img.shape}")
    if shape is not None and img.shape != tuple(shape):
        raise KinectFormatError(f"{path}: depth frame is {img.shape}, calibration says {tuple(shape)}")
    return img


@dataclass
class KinectRecording:
    """A session's Kinect folder, checked for consistency (frames listed = frames present)."""

    session_dir: Path
    calibration: FactoryCalibration
    times_s: dict   # stream -> (N,) seconds, Kinect clock

    def n_frames(self, stream: str) -> int:
        return len(self.times_s.get(stream, ()))

    def color(self, i: int) -> np.ndarray:
        return read_color(frame_path(self.session_dir, "color", i), self.calibration.color.shape)

    def depth_mm(self, i: int) -> np.ndarray:
        return read_depth(frame_path(self.session_dir, "depth", i), self.calibration.depth.shape)


def open_recording(session_dir) -> KinectRecording:
    session_dir = Path(session_dir)
    kdir = session_dir / "kinect"
    if not kdir.is_dir():
        raise KinectFormatError(f"{kdir}: no Kinect recording in this session")
    calib = read_calibration(kdir / "calibration.json")
    times = read_timestamps(kdir / "timestamps.csv", calib.tick_s)
    for stream, t in times.items():
        present = len(list((kdir / stream).glob("*.png"))) if (kdir / stream).is_dir() else 0
        if present != len(t):
            raise KinectFormatError(f"{kdir / stream}: {present} frames present, timestamps.csv lists {len(t)}")
    return KinectRecording(session_dir, calib, times)
