"""Removal of the retro-reflective markers from the depth images, as the paper describes it.

For each known marker (its centre from the Vicon, in the depth camera frame):

1. reproject it into the depth image;
2. visibility test: the median of the valid depths in a small window around it is within
   ``tol_m`` (1 cm) of the marker's depth; occluded markers are left alone;
3. for a visible marker, the object pixels of a ``window`` x ``window`` patch (10 x 10) take the
   object's depth rendered at the ground-truth pose plus a little Gaussian noise; background
   pixels (outside the rendered object) are not touched, and neither are object pixels that
   something in front hides (beyond the paper, which had no occluder near its markers).

Beyond the paper, a pixel where a time-of-flight sensor may mix two surfaces is not trusted to
the render: a ground-truth pose good to a fraction of a millimetre still moves the render by a
fraction of a pixel, so a pixel next to a depth step may read the object, what lies behind it or
a mix of both (a flying pixel), and writing the object's depth there costs up to the full step.
Such a pixel takes the render only where the measurement agrees with it (within ``edge_tol_m``,
1 cm: three standard deviations of the Kinect V2's noise at 1.5 m, and a spike of the marker's
artefact lands that close by chance only 3 % of the time); otherwise it becomes a hole (0), as
the sensor's own edge pixels often are. The pixels at risk are

- the first ring of the render's depth edges (:func:`depth_edges`, ``edge_px``);
- the pixels whose footprint (``footprint_px`` around the ray, one pixel for the sensor's mixing
  neighbourhood plus the pose's sub-pixel uncertainty) holds a depth step of a render
  ``FINE_SCALE`` times finer (:func:`footprint_steps`): a thin gap through the object (between
  a dog's legs, a brick's studs) is a dashed line at one sample per pixel, and its dashes slide
  along it as the pose moves by a fraction of a pixel;
- the pixels a moving edge swept during the depth integration (:func:`swept_by_motion`);
- the pixels within ``occluder_px`` of an occluder (a hand, a panel: something the render does
  not know, found by the measurement lying in front of it).

An object pixel hidden by an occluder keeps its measurement only where that agrees with the
occluder's depth around it (the 5 x 5 median); otherwise (an artefact of the marker on the
occluder) it becomes a hole.

The result comes with the mask of corrected pixels. :func:`inpaint_telea` is the naive
alternative (OpenCV's Telea inpainting of the same pixels) for the marker report.
"""
from __future__ import annotations

import cv2
import numpy as np

from .camera import Intrinsics, depth_m_to_mm, depth_mm_to_m, project


def marker_windows(marker_px, shape, window: int):
    """Slices ``(rows, cols)`` of the ``window`` x ``window`` patch centred on each pixel."""
    H, W = shape
    half = window // 2
    out = []
    for u, v in marker_px:
        if not (np.isfinite(u) and np.isfinite(v)):
            out.append(None)
            continue
        r0, c0 = int(round(v)) - half, int(round(u)) - half
        r1, c1 = r0 + window, c0 + window
        if r1 <= 0 or c1 <= 0 or r0 >= H or c0 >= W:
            out.append(None)
            continue
        out.append((slice(max(0, r0), min(H, r1)), slice(max(0, c0), min(W, c1))))
    return out


def visible_markers(depth_m, centres_cam_m, intr: Intrinsics, window: int = 5, tol_m: float = 0.01):
    """``(visible (M,), pixels (M, 2))``: a marker is visible when the median valid depth in a
    ``window`` x ``window`` patch at its projection is within ``tol_m`` of its depth."""
    centres = np.asarray(centres_cam_m, dtype=np.float64).reshape(-1, 3)
    uv, z = project(centres, intr)
    vis = np.zeros(len(centres), bool)
    for k, sl in enumerate(marker_windows(uv, depth_m.shape, window)):
        if sl is None or z[k] <= 0:
            continue
        patch = depth_m[sl]
        patch = patch[patch > 0]
        vis[k] = len(patch) > 0 and abs(float(np.median(patch)) - z[k]) < tol_m
    return vis, uv


def depth_edges(rendered_m, step_m: float = 0.03, width_px: int = 2):
    """Pixels of a rendered depth image (0 = background) within ``width_px`` pixels (Chebyshev) of
    a depth more than ``step_m`` farther (background counts as infinitely far): the silhouette and
    the near side of self-occlusion steps."""
    far = np.where(rendered_m > 0, rendered_m, np.float32(1e3)).astype(np.float32)
    k = np.ones((2 * width_px + 1, 2 * width_px + 1), np.uint8)
    return (rendered_m > 0) & (cv2.dilate(far, k) - far > step_m)


def footprint_steps(fine_m, rows, cols, scale: int, reach_px: float = 1.25, step_m: float = 0.05):
    r"""Pixels whose footprint holds a depth step, from a fine render.

    ``fine_m``: a depth render ``scale`` times finer than the pixels (0 = background, counted as
    infinitely far); ``rows``, ``cols``: the fine pixel on each pixel's ray
    (:meth:`sixdof.camera.PinholeToDistorted.fine_window`). A pixel is flagged when, within
    :math:`\pm` ``reach_px`` pixels (Chebyshev) of its ray, the fine depths span more than
    ``step_m``: :math:`\max_{N} z - \min_{N} z > ` ``step_m`` over the window
    :math:`N` of :math:`2 \lfloor s\,r \rceil + 1` fine pixels a side."""
    far = np.where(fine_m > 0, fine_m, np.float32(1e3)).astype(np.float32)
    k = int(round(reach_px * scale))
    ker = np.ones((2 * k + 1, 2 * k + 1), np.uint8)
    spread = cv2.dilate(far, ker) + cv2.dilate(-far, ker)      # max - min over the window
    return spread[rows, cols] > step_m


FINE_SCALE = 4          # the footprint test's render is 4 times finer than the depth image


def remove_markers(depth_m, rendered_m, marker_px, visible, window: int = 10, noise_sigma_m: float = 0.001,
                   rng: np.random.Generator | None = None, occluder_m: float = 0.02, edge_tol_m: float = 0.01,
                   edge_px: int = 1, swept=None, footprint=None, occluder_px: int = 2):
    """Replace the object pixels around each visible marker by the rendered object depth plus
    Gaussian noise (``noise_sigma_m``), except where the sensor may mix two surfaces (module
    docstring): the ``edge_px`` first rings of the render's depth edges (0: none, as the paper),
    ``footprint`` (bool image, optional: :func:`footprint_steps`), ``swept`` (bool image,
    optional: :func:`swept_by_motion`) and the pixels within ``occluder_px`` of an occluder
    (0: none). There the render is kept only where the measurement is within ``edge_tol_m`` of
    it, and the pixel becomes a hole otherwise. An occluded object pixel keeps its measurement
    where it is within ``edge_tol_m`` of the 5 x 5 median around it, and becomes a hole
    otherwise. Returns ``(corrected depth, corrected mask, windows)``: the mask holds every
    pixel changed (filled or emptied), ``windows`` the union of the visible markers' patches
    (object and background)."""
    rng = rng or np.random.default_rng(0)
    out = np.array(depth_m, dtype=np.float32, copy=True)
    mask = np.zeros(out.shape, bool)
    windows = np.zeros(out.shape, bool)
    for sl, vis in zip(marker_windows(marker_px, out.shape, window), visible):
        if sl is None or not vis:
            continue
        windows[sl] = True
    if windows.any():
        # an object pixel hidden by something in front (a hand, a panel): the 5 x 5 median of the
        # measured depth (robust to the artefact spikes; holes count as far) lying more than
        # occluder_m in front of the rendered object marks an occluder
        filled = np.where(out > 0, out, np.float32(100.0)).astype(np.float32)
        med = cv2.medianBlur(filled, 5)
        on = windows & (rendered_m > 0)
        occluded = med < rendered_m - occluder_m
        mask = on & ~occluded
        agree = np.abs(out - rendered_m) < edge_tol_m
        risky = depth_edges(rendered_m, width_px=edge_px) if edge_px > 0 else np.zeros_like(mask)
        for extra in (footprint, swept):
            if extra is not None:
                risky = risky | extra
        if occluder_px > 0 and occluded.any():
            k = np.ones((2 * occluder_px + 1, 2 * occluder_px + 1), np.uint8)
            risky = risky | cv2.dilate(occluded.astype(np.uint8), k).astype(bool)
        fill = mask & ~(risky & ~agree)
        n = int(fill.sum())
        out[fill] = rendered_m[fill] + rng.normal(0.0, noise_sigma_m, n).astype(np.float32)
        out[mask & ~fill] = 0.0
        # the occluder's own pixels: an artefact (not its depth around) leaves a hole
        artefact = on & occluded & (out > 0) & ~(np.abs(out - med) < edge_tol_m)
        out[artefact] = 0.0
        mask |= artefact
    return out, mask, windows


def swept_by_motion(rendered_start_m, rendered_end_m, step_m: float = 0.03):
    """Pixels whose rendered surface changes between the start and the end of a depth frame's
    integration (the object rendered at both poses): covered in one and not the other, or a
    depth change over ``step_m``. A time-of-flight camera mixes surfaces there."""
    a, b = np.asarray(rendered_start_m), np.asarray(rendered_end_m)
    return ((a > 0) != (b > 0)) | ((a > 0) & (b > 0) & (np.abs(a - b) > step_m))


def inpaint_telea(depth_m, mask, radius_px: int = 3):
    """The naive alternative: OpenCV's Telea inpainting of the masked pixels (on millimetres)."""
    d_mm = depth_m_to_mm(depth_m)
    return depth_mm_to_m(cv2.inpaint(d_mm, mask.astype(np.uint8), radius_px, cv2.INPAINT_TELEA))
