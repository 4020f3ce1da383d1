"""Removal of the retro-reflective markers from the depth images, as the paper describes it.

For each known marker (its centre from the Vicon, in the depth camera frame):

1. reproject it into the depth image;
2. visibility test: the median of the valid depths in a small window around it is within
   ``tol_m`` (1 cm) of the marker's depth; occluded markers are left alone;
3. for a visible marker, the object pixels of a ``window`` x ``window`` patch (10 x 10) take the
   object's depth rendered at the ground-truth pose plus a little Gaussian noise; background
   pixels (outside the rendered object) are not touched, and neither are object pixels that
   something in front hides (beyond the paper, which had no occluder near its markers).

Beyond the paper, pixels on a depth edge of the render (the silhouette, or a self-occlusion step:
the ring of pixels next to it) are not trusted to it: a ground-truth pose good to a fraction of a millimetre still moves the
silhouette by a fraction of a pixel, so a pixel there may see the object or what lies behind it,
and writing the object's depth into a background pixel costs the full depth step (up to a metre).
An edge pixel of a window takes the render only where the measurement agrees with it (within
``edge_tol_m``); otherwise it becomes a hole (0), as the sensor's own edges often are.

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


def remove_markers(depth_m, rendered_m, marker_px, visible, window: int = 10, noise_sigma_m: float = 0.001,
                   rng: np.random.Generator | None = None, occluder_m: float = 0.02, edge_tol_m: float = 0.02,
                   edge_px: int = 2, swept=None):
    """Replace the object pixels around each visible marker by the rendered object depth plus
    Gaussian noise (``noise_sigma_m``); edge pixels of the render keep the render only where the
    measurement is within ``edge_tol_m`` of it, and become holes otherwise (``edge_px``: the
    band's width, 0 to trust the render everywhere as the paper does). In the band but not in its
    first ring (the pixels next to the depth step, where a time-of-flight sensor mixes the two
    surfaces), a pixel with no measurement at all also takes the render: the hole is the
    marker's, and the silhouette is known to a fraction of a pixel. ``swept`` (bool image,
    optional) marks pixels that a moving edge crossed during the depth integration
    (:func:`swept_by_motion`): they are edge pixels of the first kind. Returns
    ``(corrected depth, corrected mask, windows)``: the mask holds every pixel changed (filled
    or emptied), ``windows`` the union of the visible markers' patches (object and background)."""
    rng = rng or np.random.default_rng(0)
    out = np.array(depth_m, dtype=np.float32, copy=True)
    mask = np.zeros(out.shape, bool)
    windows = np.zeros(out.shape, bool)
    for sl, vis in zip(marker_windows(marker_px, out.shape, window), visible):
        if sl is None or not vis:
            continue
        windows[sl] = True
    if windows.any():
        # an object pixel hidden by something in front (a hand, a panel) keeps its measurement:
        # the 5 x 5 median of the measured depth (robust to the artefact spikes; holes count as
        # far) lying more than occluder_m in front of the rendered object marks an occluder
        filled = np.where(out > 0, out, np.float32(100.0)).astype(np.float32)
        med = cv2.medianBlur(filled, 5)
        occluded = med < rendered_m - occluder_m
        mask = windows & (rendered_m > 0) & ~occluded
        edge = mask & depth_edges(rendered_m, width_px=edge_px) if edge_px > 0 else np.zeros_like(mask)
        agree = np.abs(out - rendered_m) < edge_tol_m
        if swept is not None:
            edge = edge | (mask & swept)
        fill = mask & ~(edge & ~agree)
        if edge_px > 1:
            # beyond the ring next to the step (where the sensor mixes surfaces), a missing
            # measurement is no evidence against the render: the hole is the marker's
            ring = depth_edges(rendered_m, width_px=1)
            fill |= mask & edge & ~ring & (out <= 0) & (~swept if swept is not None else True)
        n = int(fill.sum())
        out[fill] = rendered_m[fill] + rng.normal(0.0, noise_sigma_m, n).astype(np.float32)
        out[mask & ~fill] = 0.0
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
