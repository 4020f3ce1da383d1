"""Training pairs against captured frames: the same statistics of the observed image (image B)
on both sides, so that the gap between the synthetic observations a network learns from and the
crops a tracker sees can be measured rather than guessed.

For one observation (colour ``rgb`` uint8, relative depth ``rel`` in metres with missing pixels at
``far_m``, the object's pixels ``mask``), with :math:`O` the object pixels and :math:`B` the others:

- per-channel mean and standard deviation of the colour over :math:`O` (8-bit levels);
- hole rate: the share of :math:`O` with no depth (:math:`rel \\geq far`);
- background near the object's depth: the share of :math:`B` whose depth lies within
  ``half_width_m`` of the object's centre depth, :math:`|rel| < w/2` (a supporting surface, a
  hand, clutter next to the object);
- covered: the share of :math:`O`, less the pixels at a step of the object's own depth or its
  silhouette (:func:`surface_steps`), whose depth reads at least :data:`COVER_M` (15 mm) in front of
  the object's own surface there, :math:`rel < clean - 0.015` with ``clean`` the relative depth of
  the object alone (a hand holding it, an occluder); covered near: the share of :math:`O` covered
  by something less than :data:`COVER_NEAR_M` (150 mm) in front of the surface,
  :math:`clean - 0.15 < rel < clean - 0.015` (a hand in contact, rather than one further out); with
  no ``clean`` depth neither is computed.

Captured side: crops of the packaged sequences at their ground-truth poses, cut exactly as the
tracker cuts them (:class:`sixdof.trackers.render_compare.ModelCrops`), the object mask and its own
depth from the render at the ground truth. Pair side: image B of the pair store with its stored
object mask (``mask_b``), the object's own depth rendered again at pose B in the pair's window
with the pair mesh (the fine-tuning hands, ``train.finetune_hands``, are pasted at training time
and are not in the store).
Statistics are pooled over all sampled pixels (not averaged per image).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from . import atomic

STATS = ("mean_r", "mean_g", "mean_b", "std_r", "std_g", "std_b", "hole_rate", "near_background", "covered",
         "covered_near")
COVER_M = 0.015        # in front of the object's surface by this much: something covers it
COVER_NEAR_M = 0.15    # ... and by less than this: it is near the object (a hand holding it)


def surface_steps(depth, mask, step_m: float) -> np.ndarray:
    """The object pixels next to a step of the object's own depth: ``mask`` pixels whose depth
    differs from one of their 4 neighbours by more than ``step_m``, or with a neighbour off the
    object (its silhouette). There a one-pixel shift of the surface (another rasteriser, the
    sensor's resampling) reads as something in front, so ``covered`` leaves them out."""
    d = np.where(mask, np.asarray(depth, np.float64), np.inf)
    p = np.pad(d, 1, constant_values=np.inf)
    step = np.zeros(d.shape, bool)
    for nb in (p[:-2, 1:-1], p[2:, 1:-1], p[1:-1, :-2], p[1:-1, 2:]):
        with np.errstate(invalid="ignore"):
            step |= ~(np.abs(nb - d) <= step_m)
    return step & mask


class _Pool:
    """Running sums over many observations (pooled pixel statistics)."""

    def __init__(self):
        self.n_obj = 0
        self.s = np.zeros(3)
        self.s2 = np.zeros(3)
        self.holes = 0
        self.n_bg = 0
        self.near = 0
        self.images = 0
        self.n_clean = 0
        self.covered = 0
        self.covered_near = 0

    def add(self, rgb, rel, mask, half_width_m: float, far_m: float, clean=None) -> None:
        obj = np.asarray(mask, bool)
        rel = np.asarray(rel, np.float64)
        if not obj.any():
            return
        c = np.asarray(rgb, np.float64)[obj]
        self.n_obj += len(c)
        self.s += c.sum(0)
        self.s2 += np.square(c).sum(0)
        self.holes += int((rel[obj] >= far_m).sum())
        bg = rel[~obj]
        self.n_bg += len(bg)
        self.near += int((np.abs(bg) < half_width_m).sum())
        self.images += 1
        if clean is not None:
            inner = obj & ~surface_steps(clean, obj, COVER_M)
            on, surface = rel[inner], np.asarray(clean, np.float64)[inner]
            cover = (on < far_m) & (on < surface - COVER_M)
            self.n_clean += int(inner.sum())
            self.covered += int(cover.sum())
            self.covered_near += int((cover & (on > surface - COVER_NEAR_M)).sum())

    def result(self) -> dict:
        if not self.n_obj:
            return {k: np.nan for k in STATS} | {"images": 0, "object_pixels": 0}
        mean = self.s / self.n_obj
        std = np.sqrt(np.maximum(self.s2 / self.n_obj - mean ** 2, 0.0))
        return {"mean_r": mean[0], "mean_g": mean[1], "mean_b": mean[2], "std_r": std[0], "std_g": std[1],
                "std_b": std[2], "hole_rate": self.holes / self.n_obj,
                "near_background": self.near / self.n_bg if self.n_bg else np.nan,
                "covered": self.covered / self.n_clean if self.n_clean else np.nan,
                "covered_near": self.covered_near / self.n_clean if self.n_clean else np.nan,
                "images": self.images, "object_pixels": self.n_obj}


def observation_stats(rgbs, rels, masks, half_width_m: float, far_m: float, cleans=None) -> dict:
    """The module's statistics pooled over observations (sequences of arrays); ``cleans``: the
    object's own relative depth per observation, for ``covered``."""
    pool = _Pool()
    for k, (rgb, rel, mask) in enumerate(zip(rgbs, rels, masks)):
        pool.add(rgb, rel, mask, half_width_m, far_m, None if cleans is None else cleans[k])
    return pool.result()


def pair_stats(pairs_zarr, n_max: int = 512, seed: int = 0, mesh_path=None) -> dict:
    """Statistics of image B of up to ``n_max`` pairs of a pair store (:func:`sixdof.synth.open_pairs`),
    chosen at random without replacement; with the object's ``mesh_path``, ``covered`` too (the
    object rendered again at pose B, in pose A's window, with the crop mesh the pairs were drawn
    with)."""
    from .synth import FAR_M, SYNTH_CAMERA, crop_windows, open_pairs, pair_mesh_renderer, relative_depth, stored_pair_poses

    g = open_pairs(pairs_zarr)
    n = int(g.attrs["n_pairs"])
    idx = np.sort(np.random.default_rng(seed).choice(n, min(n, n_max), replace=False))
    half = float(g.attrs["width_m"]) / 2.0
    cleans = None
    if mesh_path is not None:
        spec, S = g.attrs["spec"], int(g.attrs["spec"]["crop_px"])
        T_a, T_b = stored_pair_poses(g, idx)
        r, key = pair_mesh_renderer(mesh_path, S)
        crops = crop_windows(T_a, float(g.attrs["width_m"]), spec["margin"], SYNTH_CAMERA, S)
        _, dep, _ = r.render_tiles(key, T_b, crops, rgb=False)
        cleans = relative_depth(dep, T_a[:, 2, 3][:, None, None])
    return observation_stats(g["rgb_b"][idx], g["depth_b"][idx].astype(np.float32), g["mask_b"][idx],
                             half, FAR_M, cleans)


def capture_stats(stores, mesh_path, width_m: float, margin: float, crop_px: int, every: int = 3) -> dict:
    """Statistics of the tracker's observed crops at the ground-truth pose, every ``every``-th
    valid frame of the packaged sequences ``stores``."""
    from .protocols import sequence_frames
    from .sequences import open_sequence
    from .synth import FAR_M, relative_depth
    from .trackers.render_compare import ModelCrops, mesh_key

    crops = ModelCrops(mesh_key(mesh_path), mesh_path, width_m, margin, crop_px)
    pool = _Pool()
    for store in stores:
        seq = open_sequence(store)
        keep = set(np.nonzero(seq.valid)[0][::every].tolist())
        for frame in sequence_frames(seq):
            if frame.index not in keep:
                continue
            pose = seq.poses[frame.index]
            win, _, _, dep, msk = crops.render(pose, frame.intrinsics, rgb=False)
            rgb, depth_m = crops.observed(frame, win)
            pool.add(rgb, relative_depth(depth_m, pose[2, 3]), msk > 0, width_m / 2.0, FAR_M,
                     relative_depth(dep, pose[2, 3]))
    return pool.result()


def gap_report(rows: list, out_csv, out_md) -> pd.DataFrame:
    """``rows``: dicts with ``object``, ``side`` ('pairs' or 'captures') and the statistics; the
    CSV holds them all, the Markdown one table per object, both sides next to each other."""
    df = pd.DataFrame(rows)
    atomic.write_text(out_csv, df.to_csv(index=False))
    md = ["# Training pairs against captured frames", "",
          "The observed image (B) on both sides: colour on the object (mean and std per channel, 8-bit), the share of "
          "object pixels with no depth (hole rate), and the share of background pixels within half the object's width "
          "of its centre depth (near background), and the share of object pixels that read 15 mm or more in front "
          "of the object's own surface (covered: a hand holding it, an occluder), of which less than 150 mm in front "
          "(near: a hand in contact). Captures: the tracker's crops of the "
          "packaged sequences at the ground-truth pose; pairs: image B of the object's training pairs "
          "(sixdof.domain_gap; the fine-tuning hands are pasted at training time and are not counted).", "",
          "| object | side | images | mean R / G / B | std R / G / B | hole rate (%) | near background (%) | covered (%) | covered near (%) |",
          "|---|---|---:|---|---|---:|---:|---:|---:|"]
    for r in df.itertuples(index=False):
        md.append(f"| {r.object} | {r.side} | {r.images} | {r.mean_r:.0f} / {r.mean_g:.0f} / {r.mean_b:.0f} | "
                  f"{r.std_r:.0f} / {r.std_g:.0f} / {r.std_b:.0f} | {100 * r.hole_rate:.1f} | {100 * r.near_background:.1f} | "
                  f"{100 * r.covered:.1f} | {100 * r.covered_near:.1f} |")
    atomic.write_text(out_md, "\n".join(md) + "\n")
    return df


def run_job(objects: list, pair_stores: list, sequence_stores: list, meshes: list, infos: list, crop_px: int,
            margin: float, out_csv, out_md, n_pairs: int = 512, every: int = 3) -> pd.DataFrame:
    """The Snakemake job: per benchmark object (lists aligned with ``objects``; ``sequence_stores``
    holds one list per object), the pair side and the capture side, then :func:`gap_report`."""
    from .formats import read_json

    rows = []
    for obj, pairs, seqs, mesh, info in zip(objects, pair_stores, sequence_stores, meshes, infos):
        width_m = float(read_json(info)["width_m"])
        rows.append({"object": obj, "side": "pairs", **pair_stats(pairs, n_pairs, mesh_path=mesh)})
        rows.append({"object": obj, "side": "captures", **capture_stats(seqs, mesh, width_m, margin, crop_px, every)})
    return gap_report(rows, out_csv, out_md)
