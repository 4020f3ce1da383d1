"""The packaged sequence: one zarr v3 store per (object, sequence). docs/sequence_format.md is the
user-facing description; this module is its only implementation.

Arrays (N frames, H x W colour image; depth is registered to the colour camera):

=============  =======  ===============  ==========================================================
name           dtype    shape            meaning
=============  =======  ===============  ==========================================================
rgb            uint8    (N, H, W, 3)     colour, RGB order
depth          uint16   (N, H, W)        z-depth in the colour camera, millimetres, 0 = missing
poses          float64  (N, 4, 4)        ``T_obj_to_cam``: object (mesh) frame -> colour camera,
                                         metres, OpenCV camera frame
valid          bool     (N,)             ground truth available for the frame (markers tracked)
timestamps     float64  (N,)             seconds on the Kinect clock, strictly increasing
<extra>        any      (N, ...)         optional per-frame arrays (e.g. ``depth_corrected_mask``)
=============  =======  ===============  ==========================================================

Image arrays use one frame per chunk, grouped into shards of ``frames_per_shard`` frames (one file
each); the colour array is "Sub"-predicted (:mod:`sixdof.zarr_codecs`) and zstd-compressed, the
others Blosc/zstd (:func:`_image_codecs`). Group attributes: ``format``, ``format_version``, ``object``,
``sequence``, ``scenario``, ``params``, ``fps``, ``n_frames``, ``frames_per_shard``,
``intrinsics`` (:class:`sixdof.camera.Intrinsics` as a dict), ``depth_unit`` = ``"mm"``,
``pose_convention``, ``provenance`` and ``complete``.

Writes go to a temporary sibling folder that is renamed into place when complete, so a store under
its final name is always whole.
"""
from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

import numpy as np

from . import atomic
from .camera import Intrinsics, depth_mm_to_m
from .geometry import is_pose

FORMAT_NAME = "sixdof-sequence"
FORMAT_VERSION = 2      # 2: the colour array's "Sub" prediction and zstd 1 (1: Blosc/zstd 3); both are read
POSE_CONVENTION = "T_obj_to_cam: object mesh frame to colour camera, metres, OpenCV camera frame (x right, y down, z forward)"
IMAGE_ARRAYS = ("rgb", "depth")
REQUIRED_ARRAYS = {
    "rgb": np.uint8,
    "depth": np.uint16,
    "poses": np.float64,
    "valid": np.bool_,
    "timestamps": np.float64,
}


class SequenceFormatError(ValueError):
    """A store that is not a valid sequence; the message names the store and what is wrong."""


def _compressor():
    """Blosc/zstd level 3, bit-shuffled: the depth, extra and small arrays (the colour array:
    :func:`_image_codecs`). Measured on dog's ``interaction_hard`` (45 frames, 640x360; OpenCV PNGs
    of the same frames: 15.2 MiB RGB, 8.7 MiB depth): depth 7.6 MiB; zstd 9: 7.2 MiB but 9 s to
    write; 1 MiB Blosc blocks: 7.5; chunks of 4 or 16 frames gain nothing (the sensor noise differs
    frame to frame); PNG's "Sub" prediction before it (:class:`sixdof.zarr_codecs.AxisDelta`):
    7.65 MiB, before zstd 1-3 alone: 8.4-9.0."""
    import zarr

    return zarr.codecs.BloscCodec(cname="zstd", clevel=3, shuffle="bitshuffle")


def _image_codecs(name: str, format_version: int = FORMAT_VERSION) -> dict:
    """``filters`` and ``compressors`` of an image array. Colour: PNG's "Sub" prediction along the
    image width of each channel (:class:`sixdof.zarr_codecs.AxisDelta`, axis 2 of the
    ``(frame, row, column, channel)`` chunk), then zstd level 1. Measured on dog's
    ``interaction_hard`` (45 frames, numcodecs on one frame at a time, without zarr): 15.4 MiB
    against 15.2 for OpenCV's PNGs and 19.9 for the bit-shuffled Blosc/zstd 3 of format version 1,
    decoded in 0.84 ms a frame against 0.99, encoded in 1.0 ms against 3.8. After the same
    prediction: zstd 2 15.6 MiB, zstd 3 16.3, bit-shuffled Blosc 29.2; a planar transpose before
    it 15.6; the gradient predictor (left + up - up-left) instead, at zstd 3: 4 % more; a green-based colour
    difference after it 15.9. Through zarr, a shard at a time (``scripts/benchmark_sequences.py``),
    version 2 read at 2.77-4.87x the PNG folder's speed in four runs, version 1 at 2.97-5.34x in the same
    runs (2-21 % faster: the running sum costs about 0.5 ms a frame). Depth and the other arrays:
    :func:`_compressor`; format version 1 used it for the colour array too."""
    import zarr

    from .zarr_codecs import AxisDelta

    if name == "rgb" and format_version >= 2:
        return {"filters": [AxisDelta(axis=2)], "compressors": zarr.codecs.ZstdCodec(level=1)}
    return {"compressors": _compressor()}


class SequenceWriter:
    """Stream frames into a new sequence store; whole shards are written at once.
    ``format_version=1`` writes the previous version's codecs (:func:`_image_codecs`), for
    compatibility checks and as the baseline of ``scripts/benchmark_sequences.py``.

    >>> with SequenceWriter(path, n_frames, intrinsics, attrs) as w:   # doctest: +SKIP
    ...     for f in frames:
    ...         w.append(rgb, depth_mm, pose, valid, t_s)
    """

    def __init__(self, path, n_frames: int, intrinsics: Intrinsics, attrs: dict | None = None,
                 frames_per_shard: int = 16, extra: dict | None = None, *, format_version: int = FORMAT_VERSION):
        import zarr

        if n_frames < 1:
            raise ValueError(f"{path}: a sequence needs at least one frame")
        if format_version not in (1, FORMAT_VERSION):
            raise ValueError(f"{path}: format_version {format_version!r}: this code writes 1 or {FORMAT_VERSION}")
        self.format_version = int(format_version)
        self.path = Path(path)
        self.n = int(n_frames)
        self.intr = intrinsics
        self.fps = int(frames_per_shard)
        self.attrs = dict(attrs or {})
        self.extra_spec = {k: (np.dtype(dt), tuple(shape)) for k, (dt, shape) in (extra or {}).items()}
        clash = set(self.extra_spec) & set(REQUIRED_ARRAYS)
        if clash:
            raise ValueError(f"extra arrays may not reuse the names {sorted(clash)}")
        self._ctx = atomic.atomic_path(self.path)
        self.tmp = self._ctx.__enter__()
        self._done = False
        H, W = intrinsics.height, intrinsics.width
        self.group = zarr.open_group(str(self.tmp), mode="w", zarr_format=3)
        frame_shapes = {"rgb": ((H, W, 3), np.uint8), "depth": ((H, W), np.uint16)}
        frame_shapes.update({k: (shape, dt) for k, (dt, shape) in self.extra_spec.items()})
        self.arrays = {}
        for name, (shape, dt) in frame_shapes.items():
            self.arrays[name] = self.group.create_array(
                name, shape=(self.n,) + shape, dtype=dt, chunks=(1,) + shape,
                shards=(min(self.fps, self.n),) + shape, **_image_codecs(name, self.format_version), fill_value=0,
                config={"write_empty_chunks": True},
            )
        self._buf = {name: [] for name in self.arrays}
        self._poses, self._valid, self._times = [], [], []
        self.count = 0
        self._flushed = 0

    def append(self, rgb, depth_mm, pose, valid: bool, timestamp_s: float, **extra) -> None:
        if self.count >= self.n:
            raise ValueError(f"{self.path}: more than the declared {self.n} frames")
        H, W = self.intr.height, self.intr.width
        rgb = np.asarray(rgb)
        depth_mm = np.asarray(depth_mm)
        if rgb.dtype != np.uint8 or rgb.shape != (H, W, 3):
            raise ValueError(f"{self.path}: frame {self.count}: rgb must be uint8 {(H, W, 3)}, got {rgb.dtype} {rgb.shape}")
        if depth_mm.dtype != np.uint16 or depth_mm.shape != (H, W):
            raise ValueError(f"{self.path}: frame {self.count}: depth must be uint16 millimetres {(H, W)}, "
                             f"got {depth_mm.dtype} {depth_mm.shape}")
        pose = np.asarray(pose, dtype=np.float64)
        if pose.shape != (4, 4):
            raise ValueError(f"{self.path}: frame {self.count}: pose must be 4x4, got {pose.shape}")
        if set(extra) != set(self.extra_spec):
            raise ValueError(f"{self.path}: frame {self.count}: extra arrays {sorted(extra)} != declared {sorted(self.extra_spec)}")
        self._buf["rgb"].append(rgb)
        self._buf["depth"].append(depth_mm)
        for k, v in extra.items():
            dt, shape = self.extra_spec[k]
            v = np.asarray(v)
            if v.shape != shape:
                raise ValueError(f"{self.path}: frame {self.count}: {k} must have shape {shape}, got {v.shape}")
            self._buf[k].append(v.astype(dt))
        self._poses.append(pose)
        self._valid.append(bool(valid))
        self._times.append(float(timestamp_s))
        self.count += 1
        if len(self._buf["rgb"]) == self.fps:
            self._flush()

    def _flush(self) -> None:
        k = len(self._buf["rgb"])
        if not k:
            return
        sl = slice(self._flushed, self._flushed + k)
        for name, arr in self.arrays.items():
            with self._writing(f"{name}[{sl.start}:{sl.stop}]"):
                arr[sl] = np.stack(self._buf[name])
            self._buf[name] = []
        self._flushed += k

    @contextlib.contextmanager
    def _writing(self, what: str):
        """Around one write: a failure (disk full, quota, I/O error) removes the partial store and
        raises an ``OSError`` that names the store and what could not be written."""
        try:
            yield
        except OSError as exc:
            self.abort()
            raise OSError(exc.errno, f"{self.path}: cannot write {what} ({exc.strerror}); "
                                     f"the partial store was removed") from None

    def close(self) -> Path:
        if self._done:
            return self.path
        if self.count != self.n:
            self.abort()
            raise ValueError(f"{self.path}: {self.count} frames appended, {self.n} declared")
        self._flush()
        poses = np.stack(self._poses)
        valid = np.array(self._valid, dtype=bool)
        times = np.array(self._times, dtype=np.float64)
        if valid.any() and not is_pose(poses[valid]):
            self.abort()
            raise ValueError(f"{self.path}: a pose flagged valid is not a rigid transform")
        if self.n > 1 and np.any(np.diff(times) <= 0):
            self.abort()
            raise ValueError(f"{self.path}: timestamps are not strictly increasing")
        small = {"poses": poses, "valid": valid, "timestamps": times}
        for name, data in small.items():
            with self._writing(name):
                a = self.group.create_array(name, shape=data.shape, dtype=data.dtype, chunks=data.shape,
                                            compressors=_compressor(), fill_value=0,
                                            config={"write_empty_chunks": True})  # every chunk on disk: checkable
                a[...] = data
        attrs = {
            "format": FORMAT_NAME, "format_version": self.format_version,
            "object": "", "sequence": "", "scenario": "", "params": {}, "fps": 30.0,
            **self.attrs,
            "n_frames": self.n, "frames_per_shard": self.fps,
            "intrinsics": self.intr.to_dict(), "depth_unit": "mm", "pose_convention": POSE_CONVENTION,
            "extra_arrays": sorted(self.extra_spec),
            "complete": True,
        }
        with self._writing("the store's attributes"):
            self.group.attrs.update(json.loads(json.dumps(attrs)))
        self._done = True
        self._ctx.__exit__(None, None, None)
        return self.path

    def abort(self) -> None:
        if not self._done:
            self._done = True
            self._ctx.__exit__(RuntimeError, RuntimeError("aborted"), None)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False


def write_sequence(path, rgb, depth_mm, poses, valid, timestamps_s, intrinsics: Intrinsics,
                   attrs: dict | None = None, extra: dict | None = None, frames_per_shard: int = 16, *,
                   format_version: int = FORMAT_VERSION) -> Path:
    """Write a whole sequence held in memory. ``extra`` maps names to (N, ...) arrays."""
    n = len(rgb)
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape != (n, 4, 4):
        raise ValueError(f"{path}: poses must have shape ({n}, 4, 4), got {poses.shape}")
    extra = extra or {}
    spec = {k: (np.asarray(v).dtype, np.asarray(v).shape[1:]) for k, v in extra.items()}
    with SequenceWriter(path, n, intrinsics, attrs, frames_per_shard, spec, format_version=format_version) as w:
        for i in range(n):
            w.append(rgb[i], depth_mm[i], poses[i], valid[i], timestamps_s[i],
                     **{k: np.asarray(v)[i] for k, v in extra.items()})
    return Path(path)


class Sequence:
    """A validated, read-only sequence store (see :func:`open_sequence`)."""

    def __init__(self, path: Path, group):
        self.path = path
        self.group = group
        self.attrs = dict(group.attrs)
        self.intrinsics = Intrinsics.from_dict(self.attrs["intrinsics"])
        self.poses = np.asarray(group["poses"][...])
        self.valid = np.asarray(group["valid"][...])
        self.timestamps = np.asarray(group["timestamps"][...])
        self._arrays = {}

    def __len__(self) -> int:
        return int(self.attrs["n_frames"])

    @property
    def object(self) -> str:
        return self.attrs.get("object", "")

    @property
    def name(self) -> str:
        return self.attrs.get("sequence", "")

    def _read(self, name: str, index):
        """``name[index]``; an integer reads one frame, a slice a block of frames (cheapest when
        aligned on ``frames_per_shard``: one shard read and decoded once)."""
        try:
            if name not in self._arrays:  # opening an array reads and parses its metadata
                self._arrays[name] = self.group[name]
            return np.asarray(self._arrays[name][index])
        except Exception as exc:
            raise SequenceFormatError(f"{self.path}: cannot read {name}[{index}] "
                                      f"({type(exc).__name__}: {exc}); the store is damaged") from None

    def rgb(self, i) -> np.ndarray:
        return self._read("rgb", i)

    def depth_mm(self, i) -> np.ndarray:
        return self._read("depth", i)

    def depth_m(self, i) -> np.ndarray:
        return depth_mm_to_m(self.depth_mm(i))

    def extra(self, name: str, i) -> np.ndarray:
        if name not in self.attrs.get("extra_arrays", []):
            raise KeyError(f"{self.path}: no extra array {name!r}")
        return self._read(name, i)

    def blocks(self):
        """``(first frame, rgb block, depth_mm block)`` over the whole sequence, one shard of
        ``frames_per_shard`` frames at a time (each shard read and decoded once)."""
        n, block = len(self), max(1, int(self.attrs.get("frames_per_shard", 1)))
        for start in range(0, n, block):
            sl = slice(start, min(n, start + block))
            yield start, self.rgb(sl), self.depth_mm(sl)

    def frame(self, i: int) -> dict:
        return {"rgb": self.rgb(i), "depth_mm": self.depth_mm(i), "pose": self.poses[i],
                "valid": bool(self.valid[i]), "timestamp_s": float(self.timestamps[i])}

    def __iter__(self):
        for i in range(len(self)):
            yield self.frame(i)


def chunk_file_counts(array_dir: Path, arr) -> tuple[int, int]:
    """``(present, expected)`` chunk files of a zarr v3 array (one per shard when sharded): every
    chunk is written (``write_empty_chunks``), so a missing file is a damaged store."""
    grid = arr.shards or arr.chunks
    want = int(np.prod([-(-n // c) for n, c in zip(arr.shape, grid)]))
    have = sum(len(files) for _, _, files in os.walk(array_dir / "c"))
    return have, want


def open_sequence(path) -> Sequence:
    """Open and validate a sequence store; raises :class:`SequenceFormatError` naming the problem."""
    import zarr

    from . import zarr_codecs  # noqa: F401  (registers the colour array's codec with zarr)

    path = Path(path)
    if not path.exists():
        raise SequenceFormatError(f"{path}: no such sequence store")
    if not path.is_dir() or not (path / "zarr.json").is_file():
        raise SequenceFormatError(f"{path}: not a zarr v3 store (no zarr.json)")
    try:
        group = zarr.open_group(str(path), mode="r", zarr_format=3)
        attrs = dict(group.attrs)
    except Exception as exc:
        raise SequenceFormatError(f"{path}: unreadable zarr metadata ({type(exc).__name__}: {exc})") from None
    if attrs.get("format") != FORMAT_NAME:
        raise SequenceFormatError(f"{path}: foreign store: attribute 'format' is {attrs.get('format')!r}, "
                                  f"expected {FORMAT_NAME!r}")
    version = attrs.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION or version < 1:
        raise SequenceFormatError(f"{path}: format_version {version!r} not supported (this code reads <= {FORMAT_VERSION})")
    if attrs.get("complete") is not True:
        raise SequenceFormatError(f"{path}: store is incomplete (its writer did not finish)")
    n = attrs.get("n_frames")
    for key in ("intrinsics", "n_frames", "frames_per_shard"):
        if key not in attrs:
            raise SequenceFormatError(f"{path}: missing attribute {key!r}")
    try:
        intr = Intrinsics.from_dict(attrs["intrinsics"])
    except (ValueError, TypeError) as exc:
        raise SequenceFormatError(f"{path}: bad intrinsics attribute ({exc})") from None
    expected_shape = {"rgb": (n, intr.height, intr.width, 3), "depth": (n, intr.height, intr.width),
                      "poses": (n, 4, 4), "valid": (n,), "timestamps": (n,)}
    arrays = {}
    for name in sorted(p.name for p in path.iterdir() if (p / "zarr.json").is_file()):
        try:  # an array's metadata names its codecs; a bad one (unknown codec, bad configuration) fails here
            node = group[name]
        except Exception as exc:
            raise SequenceFormatError(f"{path}: array {name!r} has unreadable metadata in {path / name / 'zarr.json'} "
                                      f"({type(exc).__name__}: {exc})") from None
        if isinstance(node, zarr.Array):
            arrays[name] = node
    names = set(arrays)
    for name, dtype in REQUIRED_ARRAYS.items():
        if name not in names:
            raise SequenceFormatError(f"{path}: missing array {name!r}")
        arr = arrays[name]
        if arr.dtype != np.dtype(dtype):
            raise SequenceFormatError(f"{path}: array {name!r} has dtype {arr.dtype}, expected {np.dtype(dtype)}")
        if tuple(arr.shape) != expected_shape[name]:
            raise SequenceFormatError(f"{path}: array {name!r} has shape {tuple(arr.shape)}, expected {expected_shape[name]}")
    for name in list(IMAGE_ARRAYS) + list(attrs.get("extra_arrays", [])):
        if name not in names:
            raise SequenceFormatError(f"{path}: missing array {name!r}")
        if arrays[name].shape[0] != n:
            raise SequenceFormatError(f"{path}: array {name!r} has {arrays[name].shape[0]} frames, expected {n}")
    for name in list(REQUIRED_ARRAYS) + list(attrs.get("extra_arrays", [])):
        have, want = chunk_file_counts(path / name, arrays[name])
        if have != want:
            raise SequenceFormatError(f"{path}: array {name!r} is truncated: {have} of {want} chunk files present "
                                      f"under {path / name / 'c'}")
    seq = Sequence(path, group)
    if seq.valid.any() and not is_pose(seq.poses[seq.valid]):
        raise SequenceFormatError(f"{path}: a pose flagged valid is not a rigid transform")
    if n > 1 and np.any(np.diff(seq.timestamps) <= 0):
        raise SequenceFormatError(f"{path}: timestamps are not strictly increasing")
    return seq
