"""Exchange with other layouts: the authors' public release and the BOP format.

Release layout (REFERENCE.md section 2), one folder per sequence ``{object}_{sequence}/``:
``{i}.png`` (8-bit RGB), ``{i}d.png`` (16-bit depth, mm, 0 = missing), ``poses.npy`` (N x 16,
row-major object-to-camera, metres, **OpenGL** camera frame), ``camera.json`` (``focalX, focalY,
centerX, centerY, width, height, distortion``), ``meta_data.json``, and the evaluation file
``ground_truth_pose.csv`` (16 values a row, header). The model is ``{object}/geometry.ply``.

BOP layout: per scene ``scene_camera.json`` (``cam_K`` row-major, ``depth_scale`` = mm per depth
unit), ``scene_gt.json`` (``obj_id``, ``cam_R_m2c`` row-major, ``cam_t_m2c`` in mm),
``scene_gt_info.json``, ``rgb/``, ``depth/``, ``mask_visib/`` with ``{im_id:06d}.png``; models in
mm as ``models/obj_{id:06d}.ply`` with ``models_info.json``. OpenCV camera frame.
"""
from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import cv2
import numpy as np

from . import atomic
from .camera import Intrinsics
from .formats import read_json, read_text
from .geometry import is_pose, m_to_mm, mm_to_m, opencv_to_opengl, opengl_to_opencv
from .images import PngFolderWriter
from .scenarios import parse_sequence
from .sequences import open_sequence, write_sequence


class ExchangeFormatError(ValueError):
    """A foreign dataset folder that cannot be read; the message names the file."""


def _read_png(path, flags=cv2.IMREAD_UNCHANGED):
    img = cv2.imread(str(path), flags)
    if img is None:
        raise ExchangeFormatError(f"{path}: unreadable or missing PNG")
    return img


def write_pose_csv(path, poses) -> None:
    """``prediction_pose.csv`` / ``ground_truth_pose.csv``: a header, then 16 values a row."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"T{i}{j}" for i in range(4) for j in range(4)])
    for T in np.asarray(poses).reshape(-1, 16):
        w.writerow([repr(float(x)) for x in T])
    atomic.write_text(path, buf.getvalue())


def read_pose_csv(path) -> np.ndarray:
    """``prediction_pose.csv`` / ``ground_truth_pose.csv`` as (N, 4, 4): a header row (optional),
    then one row of 16 values per frame (row-major 4x4). A row of 16 NaN (``nan``) is the "lost"
    marker of a tracker that has no pose for the frame (docs/tracking.md); any other non-finite or
    non-numeric value, or a row of another length, is rejected with its line and column."""
    path = Path(path)
    rows = list(csv.reader(io.StringIO(read_text(path, ExchangeFormatError, "pose file"))))
    first = 1 if rows and rows[0] and not _is_number(rows[0][0]) else 0
    out = []
    for ln, r in enumerate(rows[first:], start=first + 1):
        if not r:
            continue
        if len(r) != 16:
            raise ExchangeFormatError(f"{path}, line {ln}: {len(r)} values, expected 16 (a row-major 4x4 pose)")
        vals = []
        for col, x in enumerate(r, start=1):
            try:
                vals.append(float(x))
            except ValueError:
                raise ExchangeFormatError(f"{path}, line {ln}, column {col}: {x!r} is not a number") from None
        vals = np.array(vals)
        lost = np.isnan(vals)
        if not (np.isfinite(vals).all() or lost.all()):
            col = int(np.nonzero(~np.isfinite(vals))[0][0]) + 1
            raise ExchangeFormatError(f"{path}, line {ln}, column {col}: {r[col - 1]!r}: a pose is 16 finite values, "
                                      f"or 16 NaN for a lost frame")
        out.append(vals)
    if not out:
        raise ExchangeFormatError(f"{path}: no pose rows")
    return np.array(out).reshape(-1, 4, 4)


def _is_number(s) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


# ------------------------------------------------------------------------------- release
def export_release(store, out_root, mesh_path=None, threads: int = 1) -> Path:
    """Write a packaged sequence in the release layout under ``out_root``. Invalid frames get an
    identity pose in ``poses.npy`` and are listed in ``meta_data.json``. Frames are read a shard
    at a time and their PNGs encoded by ``threads`` threads (:class:`sixdof.images.PngFolderWriter`,
    compression level 1, run-length strategy); the folder is written atomically."""
    seq = open_sequence(store)
    obj, name = seq.object, seq.name
    out = Path(out_root) / f"{obj}_{name}"
    with atomic.atomic_path(out) as tmp:
        tmp.mkdir(parents=True)
        with PngFolderWriter(threads) as w:
            for start, rgb, depth in seq.blocks():
                for k in range(len(rgb)):
                    w.put(tmp / f"{start + k}.png", rgb[k])
                    w.put(tmp / f"{start + k}d.png", depth[k])
        poses = np.where(seq.valid[:, None, None], seq.poses, np.eye(4))
        gl = opencv_to_opengl(poses)
        np.save(tmp / "poses.npy", gl.reshape(len(seq), 16))
        write_pose_csv(tmp / "ground_truth_pose.csv", gl)
        intr = seq.intrinsics
        atomic.write_json(tmp / "camera.json", {"focalX": intr.fx, "focalY": intr.fy, "centerX": intr.cx, "centerY": intr.cy,
                                                "width": intr.width, "height": intr.height, "distortion": list(intr.dist)})
        atomic.write_json(tmp / "meta_data.json", {"object": obj, "sequence": name, "fps": seq.attrs.get("fps"),
                                                   "timestamps_s": seq.timestamps.tolist(),
                                                   "invalid_frames": np.nonzero(~seq.valid)[0].tolist(),
                                                   "pose_convention": "row-major object-to-camera, metres, OpenGL camera frame"})
    if mesh_path is not None:
        _write_geometry(mesh_path, Path(out_root) / obj)
    return out


def _write_geometry(mesh_path, obj_dir) -> None:
    """``{object}/geometry.ply`` of the release layout (metres)."""
    from .meshes import load_mesh

    Path(obj_dir).mkdir(parents=True, exist_ok=True)
    atomic.write_bytes(Path(obj_dir) / "geometry.ply", load_mesh(mesh_path).export(file_type="ply"))


def export_release_dataset(stores, meshes_by_object: dict, out_root, threads: int = 1) -> Path:
    """Every store in the release layout, plus ``{object}/geometry.ply`` for each object."""
    out_root = Path(out_root)
    with atomic.atomic_path(out_root) as tmp:
        tmp.mkdir(parents=True)
        for store in stores:
            export_release(store, tmp, threads=threads)
        for obj, mesh in meshes_by_object.items():
            _write_geometry(mesh, tmp / obj)
    return out_root


def _release_frame_count(seq_dir: Path) -> int:
    """Number of frames of a release folder: ``0.png .. {n-1}.png`` and ``0d.png .. {n-1}d.png``,
    both complete (a gap or a count mismatch names the first missing file)."""
    idx = {"color": set(), "depth": set()}
    for f in seq_dir.iterdir():
        m = re.fullmatch(r"([0-9]+)(d?)\.png", f.name)
        if m:
            idx["depth" if m.group(2) else "color"].add(int(m.group(1)))
    n = max(len(idx["color"]), len(idx["depth"]))
    for stream, suffix in (("color", ""), ("depth", "d")):
        missing = sorted(set(range(n)) - idx[stream])
        if missing:
            raise ExchangeFormatError(f"{seq_dir / f'{missing[0]}{suffix}.png'}: missing ({len(idx['color'])} colour and "
                                      f"{len(idx['depth'])} depth PNGs in {seq_dir})")
    return n


def _release_image(path: Path, shape, depth: bool) -> np.ndarray:
    """One release frame, checked: 8-bit RGB or 16-bit depth (mm), of the size camera.json gives."""
    img = _read_png(path)
    if depth and (img.dtype != np.uint16 or img.ndim != 2):
        raise ExchangeFormatError(f"{path}: depth PNG must be 16-bit single channel (mm), got {img.dtype} "
                                  f"with {1 if img.ndim == 2 else img.shape[2]} channel(s)")
    if not depth and (img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3):
        raise ExchangeFormatError(f"{path}: colour PNG must be 8-bit RGB, got {img.dtype} "
                                  f"with {1 if img.ndim == 2 else img.shape[2]} channel(s)")
    if img.shape[:2] != tuple(shape):
        raise ExchangeFormatError(f"{path}: {img.shape[1]}x{img.shape[0]} pixels, camera.json says "
                                  f"{shape[1]}x{shape[0]}")
    return img if depth else cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def read_release_folder(seq_dir) -> dict:
    """A sequence folder of the release layout, checked file by file and across files: camera.json
    and meta_data.json against their schemas, as many poses as PNGs, every frame's bit depth and
    size, finite rigid poses except on the frames meta_data.json lists as invalid, timestamps (if
    given) one per frame and increasing, and an object and sequence that match the folder's name.
    Returns ``rgb, depth (mm), poses_gl (N, 4, 4), valid, timestamps_s (or None), intrinsics,
    meta, object, sequence``."""
    seq_dir = Path(seq_dir)
    if not seq_dir.is_dir():
        raise ExchangeFormatError(f"{seq_dir}: no such sequence folder")
    cam_path = seq_dir / "camera.json"
    cam = read_json(cam_path, "release_camera", ExchangeFormatError, "camera description")
    intr = Intrinsics(cam["focalX"], cam["focalY"], cam["centerX"], cam["centerY"], cam["width"], cam["height"],
                      tuple(cam.get("distortion") or (0.0,) * 5))
    problem = intr.principal_point_problem(("centerX", "centerY"))
    if problem:
        raise ExchangeFormatError(f"{cam_path}: {problem}")
    meta_path = seq_dir / "meta_data.json"
    meta = read_json(meta_path, "release_meta", ExchangeFormatError) if meta_path.is_file() else {}
    obj, _, name = seq_dir.name.partition("_")
    for key, want in (("object", obj), ("sequence", name)):
        if key in meta and meta[key] != want:
            raise ExchangeFormatError(f"{meta_path}: key '{key}': {meta[key]!r} does not match the folder name "
                                      f"{seq_dir.name!r} (expected {want!r})")
    pose_path = seq_dir / "poses.npy"
    try:
        flat = np.load(pose_path, allow_pickle=False)
    except FileNotFoundError:
        raise ExchangeFormatError(f"{pose_path}: not found") from None
    except (ValueError, OSError, EOFError) as exc:
        raise ExchangeFormatError(f"{pose_path}: not a readable .npy array ({exc})") from None
    if flat.ndim != 2 or flat.shape[1] != 16 or not np.issubdtype(flat.dtype, np.floating):
        raise ExchangeFormatError(f"{pose_path}: expected shape (N, 16) of floats, got {flat.shape} {flat.dtype}")
    n = len(flat)
    n_png = _release_frame_count(seq_dir)
    if n_png != n:
        raise ExchangeFormatError(f"{pose_path}: {n} poses, but {seq_dir} holds {n_png} frames (0.png.."
                                  f"{n_png - 1}.png): one pose a frame expected")
    invalid = np.zeros(n, bool)
    for k, i in enumerate(meta.get("invalid_frames", [])):
        if i >= n:
            raise ExchangeFormatError(f"{meta_path}: key 'invalid_frames[{k}]': frame {i}, the sequence has {n} frames")
        invalid[i] = True
    poses_gl = flat.astype(np.float64).reshape(n, 4, 4)
    checked = ~invalid
    # one batched check; only a failing file is walked row by row to name the first bad row
    ok = np.isfinite(poses_gl[checked]).all() and (not checked.any() or is_pose(poses_gl[checked], atol=1e-4))
    for i in ([] if ok else np.nonzero(checked)[0]):
        if not np.isfinite(poses_gl[i]).all():
            raise ExchangeFormatError(f"{pose_path}: row {i}: non-finite pose values, and meta_data.json does not "
                                      f"list frame {i} in invalid_frames")
        if not is_pose(poses_gl[i], atol=1e-4):
            raise ExchangeFormatError(f"{pose_path}: row {i}: not a rigid transform (row-major 4x4 expected)")
    times = None
    if "timestamps_s" in meta:
        times = np.array(meta["timestamps_s"], dtype=np.float64)
        if len(times) != n:
            raise ExchangeFormatError(f"{meta_path}: key 'timestamps_s': {len(times)} values for {n} frames")
        if n > 1 and np.any(np.diff(times) <= 0):
            k = int(np.nonzero(np.diff(times) <= 0)[0][0]) + 1
            raise ExchangeFormatError(f"{meta_path}: key 'timestamps_s[{k}]': {times[k]} s after {times[k - 1]} s "
                                      f"(strictly increasing expected)")
    rgb = np.stack([_release_image(seq_dir / f"{i}.png", intr.shape, False) for i in range(n)])
    depth = np.stack([_release_image(seq_dir / f"{i}d.png", intr.shape, True) for i in range(n)])
    return {"rgb": rgb, "depth": depth, "poses_gl": poses_gl, "valid": ~invalid, "timestamps_s": times,
            "intrinsics": intr, "meta": meta, "object": obj, "sequence": name}


def import_release(seq_dir, out_store, fps: float = 30.0) -> Path:
    """Package a sequence folder of the release layout (checked by :func:`read_release_folder`)
    into the zarr format; frames listed invalid get an identity pose and ``valid`` False."""
    seq_dir = Path(seq_dir)
    r = read_release_folder(seq_dir)
    n, valid = len(r["poses_gl"]), r["valid"]
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[valid] = opengl_to_opencv(r["poses_gl"][valid])
    times = r["timestamps_s"] if r["timestamps_s"] is not None else np.arange(n) / fps
    attrs = {"object": r["object"], "sequence": r["sequence"], "fps": r["meta"].get("fps") or fps,
             "provenance": {"imported_from": str(seq_dir), "layout": "authors' release"}}
    try:
        attrs.update(parse_sequence(attrs["sequence"]))
    except ValueError:
        attrs.update({"scenario": "unknown", "params": {}})
    return write_sequence(out_store, r["rgb"], r["depth"], poses, valid, times, r["intrinsics"], attrs)


# ----------------------------------------------------------------------------------- BOP
def export_bop(stores, meshes_by_object: dict, out_root, mask_tolerance_mm: float = 15.0, threads: int = 1) -> Path:
    """Write sequences as BOP scenes (one scene per sequence, numbered in order) with models in
    mm. ``mask_visib``: the rendered object where the observed depth is missing or not more than
    ``mask_tolerance_mm`` in front of it. PNGs are encoded by ``threads`` threads while the next
    mask renders (:class:`sixdof.images.PngFolderWriter`)."""
    from .meshes import load_mesh, mesh_info
    from .render import get_renderer

    out_root = Path(out_root)
    obj_ids = {o: k + 1 for k, o in enumerate(sorted(meshes_by_object))}
    r = get_renderer()
    with atomic.atomic_path(out_root) as tmp:
        (tmp / "models").mkdir(parents=True)
        info = {}
        for o, k in obj_ids.items():
            m = load_mesh(meshes_by_object[o])
            r.add_mesh(f"bop_{o}", m)
            mi = mesh_info(m)
            mm = m.copy()
            mm.apply_scale(m_to_mm(1.0))
            atomic.write_bytes(tmp / "models" / f"obj_{k:06d}.ply", mm.export(file_type="ply"))
            lo, size = m_to_mm(mi["min_m"]), m_to_mm(mi["size_m"])
            info[str(k)] = {"diameter": float(m_to_mm(mi["diameter_m"])), "min_x": lo[0], "min_y": lo[1], "min_z": lo[2],
                            "size_x": size[0], "size_y": size[1], "size_z": size[2], "object": o}
        atomic.write_json(tmp / "models" / "models_info.json", info)
        scenes = {}
        for s_id, store in enumerate(stores, start=1):
            seq = open_sequence(store)
            sd = tmp / f"{s_id:06d}"
            for sub in ("rgb", "depth", "mask_visib"):
                (sd / sub).mkdir(parents=True)
            cams, gts, gt_info = {}, {}, {}
            with PngFolderWriter(threads) as w:
                for start, rgb, depth in seq.blocks():
                    for k in range(len(rgb)):
                        i = start + k
                        _bop_frame(w, sd, i, rgb[k], depth[k], seq, r, obj_ids, mask_tolerance_mm, cams, gts, gt_info)
            atomic.write_json(sd / "scene_camera.json", cams)
            atomic.write_json(sd / "scene_gt.json", gts)
            atomic.write_json(sd / "scene_gt_info.json", gt_info)
            scenes[f"{s_id:06d}"] = {"object": seq.object, "sequence": seq.name}
        atomic.write_json(tmp / "scenes.json", scenes)
    return out_root


def _bop_frame(w, sd, i, rgb, d_mm, seq, r, obj_ids, mask_tolerance_mm, cams, gts, gt_info) -> None:
    """One frame of a BOP scene: its images (through the writer ``w``), camera, truth and mask."""
    w.put(sd / "rgb" / f"{i:06d}.png", rgb)
    w.put(sd / "depth" / f"{i:06d}.png", d_mm)
    cams[str(i)] = {"cam_K": seq.intrinsics.K.ravel().tolist(), "depth_scale": 1.0}
    if not seq.valid[i]:
        gts[str(i)] = []
        gt_info[str(i)] = []
        return
    T = seq.poses[i]
    gts[str(i)] = [{"obj_id": obj_ids[seq.object], "cam_R_m2c": T[:3, :3].ravel().tolist(),
                    "cam_t_m2c": m_to_mm(T[:3, 3]).tolist()}]
    res = r.render([(f"bop_{seq.object}", T)], seq.intrinsics, rgb=False)
    full = res.mask > 0
    obs = d_mm.astype(np.float64)
    vis = full & ((obs == 0) | (obs >= m_to_mm(res.depth) - mask_tolerance_mm))
    w.put(sd / "mask_visib" / f"{i:06d}_000000.png", (vis * 255).astype(np.uint8))
    gt_info[str(i)] = [{"bbox_obj": _bbox(full), "bbox_visib": _bbox(vis), "px_count_all": int(full.sum()),
                        "px_count_valid": int((full & (obs > 0)).sum()), "px_count_visib": int(vis.sum()),
                        "visib_fract": float(vis.sum() / max(1, full.sum()))}]


def _bbox(mask):
    vv, uu = np.nonzero(mask)
    if not len(vv):
        return [-1, -1, 0, 0]
    return [int(uu.min()), int(vv.min()), int(uu.max() - uu.min() + 1), int(vv.max() - vv.min() + 1)]


def read_bop_scene(scene_dir):
    """``(rgb (N, H, W, 3), depth_mm (N, H, W), poses (N, 4, 4) metres with NaN where no GT,
    K (3, 3))`` of one BOP scene written by :func:`export_bop`."""
    scene_dir = Path(scene_dir)
    cams = read_json(scene_dir / "scene_camera.json", error=ValueError)
    gts = read_json(scene_dir / "scene_gt.json", error=ValueError)
    ids = sorted(int(k) for k in cams)
    rgb = np.stack([cv2.cvtColor(_read_png(scene_dir / "rgb" / f"{i:06d}.png", cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB) for i in ids])
    depth = np.stack([_read_png(scene_dir / "depth" / f"{i:06d}.png") * np.float64(cams[str(i)]["depth_scale"]) for i in ids])
    poses = np.full((len(ids), 4, 4), np.nan)
    for n, i in enumerate(ids):
        if gts[str(i)]:
            g = gts[str(i)][0]
            poses[n] = np.eye(4)
            poses[n, :3, :3] = np.array(g["cam_R_m2c"]).reshape(3, 3)
            poses[n, :3, 3] = mm_to_m(g["cam_t_m2c"])
    K = np.array(cams[str(ids[0])]["cam_K"]).reshape(3, 3)
    return rgb, depth.astype(np.uint16), poses, K
