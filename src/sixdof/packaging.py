"""Packaging: one validated zarr sequence (:mod:`sixdof.sequences`) per (object, sequence).

Per depth frame: the depth correction is applied, the markers are removed in the depth camera's
own image (where their artefacts are, :mod:`sixdof.markers`), then the depth is registered to the
colour camera with the factory calibration; the mask of corrected pixels is registered alike.
Colour frames, ground-truth poses (colour times) and validity come along. A side file keeps, for
the marker report, the corrected pixels of every frame (before, after, and with Telea inpainting).
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from . import atomic, kinect
from .calibration import apply_depth_correction
from .camera import PinholeToDistorted, depth_m_to_mm, depth_mm_to_m, register_depth
from .formats import read_json
from .geometry import inverse, m_to_mm, mm_to_m, ms_to_s
from .ground_truth import read_fit, read_poses, smoothing_candidates_s
from .images import colourise_depth, write_png
from .markers import FINE_SCALE, footprint_steps, inpaint_telea, marker_windows, remove_markers, swept_by_motion, visible_markers
from .sequences import SequenceWriter, open_sequence


def package_sequence(raw_dir, kinect_json, sync_json, depth_json, objcal_json, gt_table, mesh_path, out_zarr,
                     out_markers_npz, out_sheet_png, window_px: int = 10, noise_mm: float = 1.0, visibility_tol_m: float = 0.01, edge_px: int = 1,
                     seed: int = 0, frames_per_shard: int = 16, config_hash: str = "", integration_ms: float = 12.0,
                     smooth_ms: float = 0.0, smooth_order: int = 2, footprint_px: float = 1.25,
                     smooth_candidates_ms=None) -> dict:
    """Package one sequence (module docstring). ``integration_ms``: the span of one depth frame's
    exposure; where the ground truth moves during it, the pixels a moving edge swept are not
    trusted to the render in marker removal (:func:`sixdof.markers.swept_by_motion`).
    ``footprint_px``: reach of the footprint test (:func:`sixdof.markers.footprint_steps`, on a
    render :data:`sixdof.markers.FINE_SCALE` times finer over the markers' windows; 0 turns it off).
    ``smooth_ms``, ``smooth_order``, ``smooth_candidates_ms``: the ground truth's Vicon smoothing
    (:func:`sixdof.ground_truth.ground_truth`), for the poses at the depth frames: the fit that
    ``gt_table`` keeps (:func:`sixdof.ground_truth.read_fit`), which must be one of these, else
    (a table that keeps none) chosen again as the ground truth chose it."""
    from .capture import Chain
    from .meshes import load_mesh
    from .render import get_renderer
    from .scenarios import parse_sequence

    raw_dir = Path(raw_dir)
    rec = kinect.open_recording(raw_dir)
    calib = rec.calibration
    chain = Chain(raw_dir, kinect_json, sync_json, smooth_s=ms_to_s(smooth_ms), smooth_order=smooth_order,
                  smooth_candidates=smoothing_candidates_s(smooth_candidates_ms))
    obj, seq = chain.info["object"], chain.info["sequence"]
    fit = read_fit(gt_table)
    if fit is not None:
        if fit["subject"] != obj:
            raise ValueError(f"{gt_table}: its Vicon fit is of subject {fit['subject']!r}, not of {raw_dir}'s "
                             f"object {obj!r}")
        try:
            chain.use_fit(obj, fit)
        except ValueError as e:
            raise ValueError(f"{gt_table}: made with another Vicon fit than the configuration's "
                             f"(calibration.gt_smooth_*; rerun the ground truth): {e}") from None
    correction = read_json(depth_json)
    T_obj_to_objm = np.array(read_json(objcal_json)["T_obj_to_objm"])
    _, t_color, poses, valid = read_poses(gt_table)
    n = rec.n_frames("color")
    if len(poses) != n or rec.n_frames("depth") != n:
        raise ValueError(f"{gt_table}: {len(poses)} poses for {n} colour / {rec.n_frames('depth')} depth frames of {raw_dir}")
    T_c2d = inverse(calib.T_depth_to_color)
    t_depth = rec.times_s["depth"]
    T_objm_knt, ok_d = chain.body_to_knt(obj, t_depth)
    T_obj_dpt = np.full_like(T_objm_knt, np.nan)
    T_obj_dpt[ok_d] = T_c2d @ T_objm_knt[ok_d] @ T_obj_to_objm
    half_s = ms_to_s(integration_ms) / 2.0
    span = [chain.body_to_knt(obj, t_depth + sgn * half_s) for sgn in (-1, 1)]
    ok_span = ok_d & span[0][1] & span[1][1]
    markers_knt = chain.markers_in_knt(obj, t_depth)
    mapper = PinholeToDistorted(calib.depth)
    r = get_renderer()
    key = f"package:{Path(mesh_path).resolve()}"   # uploaded once per process (package_object_job)
    if not r.has_mesh(key):
        r.add_mesh(key, load_mesh(mesh_path))
    rng = np.random.default_rng(seed)
    rows, object_px, corrected_px = [], np.zeros(n, np.int64), np.zeros(n, np.int64)
    best = (0, None, None, None)  # the frame with the most corrected pixels, for the contact sheet
    attrs = {"object": obj, "sequence": seq, **parse_sequence(seq), "fps": float(1.0 / np.median(np.diff(t_color))) if n > 1 else 30.0,
             "provenance": {"raw": str(raw_dir), "kinect_calibration": read_json(kinect_json), "sync": read_json(sync_json),
                            "depth_correction": correction, "object_calibration": read_json(objcal_json),
                            "marker_removal": {"window_px": window_px, "noise_mm": noise_mm, "visibility_tol_m": visibility_tol_m,
                                               "edge_px": edge_px, "integration_ms": integration_ms,
                                               "footprint_px": footprint_px, "fine_scale": FINE_SCALE},
                            "config_hash": config_hash}}
    attrs["provenance"]["kinect_calibration"].pop("delta_s", None)
    with SequenceWriter(out_zarr, n, calib.color, attrs, frames_per_shard,
                        extra={"depth_corrected_mask": (np.bool_, calib.color.shape)}) as w:
        for i in range(n):
            z = apply_depth_correction(depth_mm_to_m(rec.depth_mm(i)), correction)
            fixed, mask = z, np.zeros(z.shape, bool)
            if ok_d[i]:
                rendered = mapper(r.render([(key, T_obj_dpt[i])], mapper.pinhole, rgb=False).depth)
                m_dpt = markers_knt[i] @ T_c2d[:3, :3].T + T_c2d[:3, 3]
                m_dpt = m_dpt[np.isfinite(m_dpt).all(axis=1)]
                vis, uv = visible_markers(z, m_dpt, calib.depth, tol_m=visibility_tol_m)
                swept = None
                if vis.any() and ok_span[i]:
                    ends = [T_c2d @ sp[0][i] @ T_obj_to_objm for sp in span]
                    if not np.allclose(ends[0], ends[1], atol=1e-4):  # moved over 0.1 mm: render both ends
                        swept = swept_by_motion(*(mapper(r.render([(key, T)], mapper.pinhole, rgb=False).depth)
                                                  for T in ends))
                foot = None
                if vis.any() and footprint_px > 0:
                    foot = _footprint(r, key, T_obj_dpt[i], mapper, uv[vis], window_px, footprint_px)
                fixed, mask, windows = remove_markers(z, rendered, uv, vis, window_px, mm_to_m(noise_mm), rng,
                                                      edge_px=edge_px, swept=swept, footprint=foot)
                object_px[i], corrected_px[i] = int((rendered > 0).sum()), int(mask.sum())
                if mask.sum() > best[0]:
                    best = (int(mask.sum()), z.copy(), fixed.copy(), mask.copy())
                if windows.any():
                    # the naive alternative fills the same pixels, and does not take holes for data
                    near = cv2.dilate(windows.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
                    telea = inpaint_telea(z, mask | (near & (z <= 0)))
                    vv, uu = np.nonzero(windows)
                    rows.append(np.column_stack([np.full(len(vv), i), vv, uu, rendered[vv, uu] > 0,
                                                 z[vv, uu], fixed[vv, uu], telea[vv, uu]]))
            reg, reg_mask = register_depth(fixed, calib.depth, calib.color, calib.T_depth_to_color,
                                           rays=mapper.rays[..., :2], values=mask)
            w.append(rec.color(i), depth_m_to_mm(reg), poses[i] if valid[i] else np.eye(4), bool(valid[i]), t_color[i],
                     depth_corrected_mask=reg_mask)
    pix = np.concatenate(rows) if rows else np.zeros((0, 7))
    with atomic.atomic_path(out_markers_npz) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, frame=pix[:, 0].astype(np.int32), v=pix[:, 1].astype(np.int32), u=pix[:, 2].astype(np.int32),
                                on_object=pix[:, 3].astype(bool), before_m=pix[:, 4].astype(np.float32),
                                ours_m=pix[:, 5].astype(np.float32), telea_m=pix[:, 6].astype(np.float32),
                                object_px=object_px, corrected_px=corrected_px)
    _marker_sheet(out_sheet_png, *best[1:])
    share = float(corrected_px.sum() / max(1, object_px.sum()))
    return {"frames": n, "valid": int(valid.sum()), "corrected_share_of_object_px": share}


def _footprint(renderer, key, T_obj_dpt, mapper, marker_px, window_px: int, reach_px: float):
    """:func:`sixdof.markers.footprint_steps` over the bounding box of the markers' windows (the
    fine render covers that box only), as a bool image of the depth camera's size."""
    shape = mapper.intr.shape
    boxes = [sl for sl in marker_windows(marker_px, shape, window_px) if sl is not None]
    out = np.zeros(shape, bool)
    if not boxes:
        return out
    rows = slice(min(b[0].start for b in boxes), max(b[0].stop for b in boxes))
    cols = slice(min(b[1].start for b in boxes), max(b[1].stop for b in boxes))
    fine, (r, c) = mapper.fine_window(rows, cols, FINE_SCALE, reach_px + 1.0)
    depth = renderer.render([(key, T_obj_dpt)], fine, rgb=False).depth
    out[rows, cols] = footprint_steps(depth, r, c, FINE_SCALE, reach_px)
    return out


def package_object_job(raw_dirs, gt_tables, kinect_json, sync_json, depth_json, objcal_json, mesh_path, out_stores,
                       out_markers, out_sheets, seeds, out_csv=None, log=None, **options) -> list:
    """The Snakemake job of one object's sequences: :func:`package_sequence` for each, the k-th
    sequence from ``raw_dirs[k]`` and ``gt_tables[k]`` to ``out_stores[k]``, ``out_markers[k]`` and
    ``out_sheets[k]`` (each written atomically) with marker noise drawn from ``seeds[k]``, in one
    process (one renderer start, the mesh uploaded once) instead of one per sequence; the same files as one job per
    sequence. Then, with ``out_csv``, the object's sheet of its stores (:func:`sequence_sheet`),
    written last: the one input by which the tracking jobs name the object's sequences
    (:func:`sheet_stores`). ``options``: :func:`package_sequence`'s keywords. Returns the
    per-sequence summaries."""
    lists = (raw_dirs, gt_tables, out_stores, out_markers, out_sheets, seeds)
    if len({len(x) for x in lists}) != 1:
        raise ValueError(f"package_object_job: {len(raw_dirs)} raw folders, {len(gt_tables)} ground-truth tables, "
                         f"{len(out_stores)} stores, {len(out_markers)} marker files, {len(out_sheets)} sheets, "
                         f"{len(seeds)} seeds: one of each per sequence")
    out = []
    for raw, gt, store, markers, sheet, seed in zip(*lists):
        out.append(package_sequence(raw, kinect_json, sync_json, depth_json, objcal_json, gt, mesh_path, store, markers, sheet,
                                    seed=seed, **options))
        if log is not None:
            log.info("%s: %s", store, out[-1])
    if out_csv is not None:
        sequence_sheet(out_stores, out_csv)
    return out


SHEET_COLUMNS = ("object", "sequence", "scenario", "frames", "valid_frames", "fps", "path")  # and param_<name>


def sequence_sheet(stores, out_csv) -> pd.DataFrame:
    """One row per packaged sequence store: object, sequence, scenario, parameters
    (``param_<name>``), frame counts, fps and the store's path, written atomically to ``out_csv``:
    an object's sheet (rule package_object) and the run's index of every store (rule
    dataset_index)."""
    rows = []
    for p in stores:
        s = open_sequence(p)
        a = s.attrs
        rows.append({"object": a["object"], "sequence": a["sequence"], "scenario": a["scenario"],
                     **{f"param_{k}": v for k, v in a.get("params", {}).items()},
                     "frames": len(s), "valid_frames": int(s.valid.sum()), "fps": a["fps"], "path": str(p)})
    df = pd.DataFrame(rows)
    atomic.write_text(out_csv, df.to_csv(index=False))
    return df


def read_sequence_sheet(path) -> pd.DataFrame:
    """A sheet of :func:`sequence_sheet`; ``ValueError`` naming the file when it is not one (a
    column missing, a sequence listed twice)."""
    try:
        df = pd.read_csv(path, float_precision="round_trip")  # the fps as written, to the last digit
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a sequence sheet ({e})") from e
    missing = [c for c in SHEET_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: not a sequence sheet: no column {', '.join(missing)}")
    twice = df.loc[df.duplicated(["object", "sequence"]), "sequence"].tolist()
    if twice:
        raise ValueError(f"{path}: sequence listed twice: {', '.join(map(str, twice))}")
    return df


def sheet_stores(sheet_csv, obj: str, sequences) -> list:
    """The stores of object ``obj``'s ``sequences``, in that order, as its sequence sheet names
    them (:func:`sequence_sheet`, written by the packaging job): a tracking job's inputs. Each
    store must exist and hold the frames the sheet says; ``ValueError`` naming the sheet and the
    sequence otherwise (a sheet from another run, a store removed or rewritten since)."""
    df = read_sequence_sheet(sheet_csv)
    rows = df[df.object.astype(str) == str(obj)].set_index("sequence")
    out = []
    for name in sequences:
        if name not in rows.index:
            raise ValueError(f"{sheet_csv}: no sequence {name!r} of object {obj!r}")
        path, frames = str(rows.loc[name, "path"]), int(rows.loc[name, "frames"])
        if not Path(path).exists():
            raise ValueError(f"{sheet_csv}: the store of {obj}/{name}, {path}, does not exist")
        n = len(open_sequence(path))
        if n != frames:
            raise ValueError(f"{sheet_csv}: {path} holds {n} frames, the sheet says {frames}: package {obj} again")
        out.append(path)
    return out


def _marker_sheet(path, before, after, mask, pad: int = 25):
    """Depth before and after marker removal, and the corrected pixels, around the object."""
    if before is None:
        img = np.zeros((64, 192, 3), np.uint8)
    else:
        vv, uu = np.nonzero(mask)
        r0, r1 = max(0, vv.min() - pad), min(mask.shape[0], vv.max() + pad)
        c0, c1 = max(0, uu.min() - pad), min(mask.shape[1], uu.max() + pad)
        sl = (slice(r0, r1), slice(c0, c1))
        d = after[sl][after[sl] > 0]
        lo, hi = (m_to_mm(np.percentile(d, 2)) - 50, m_to_mm(np.percentile(d, 98)) + 50) if len(d) else (400, 2500)
        tiles = [colourise_depth(depth_m_to_mm(x[sl]), lo, hi) for x in (before, after)]
        tiles.append(np.repeat((mask[sl] * 255).astype(np.uint8)[..., None], 3, axis=2))
        img = np.concatenate(tiles, axis=1)
        scale = max(1, 240 // img.shape[0])
        img = cv2.resize(img, (img.shape[1] * scale, img.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
    write_png(path, img)
