"""Image files and pictures for people: the one PNG writer (atomic) and the depth colour map of
contact sheets and overlays."""
from __future__ import annotations

import cv2
import numpy as np

from . import atomic


def write_png(path, img, rgb: bool = True, compression: int = 3) -> None:
    """Write ``img`` as PNG, atomically. ``rgb``: a 3-channel image is RGB (converted to OpenCV's
    BGR); single-channel images (8 or 16 bit) are written as they are."""
    if rgb and img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, compression])
    if not ok:
        raise ValueError(f"{path}: cannot encode a {img.dtype} {img.shape} image as PNG")
    atomic.write_bytes(path, buf.tobytes())


def colourise_depth(d_mm, lo=400, hi=2500):
    """uint16 depth (mm) -> RGB with the turbo colour map over [lo, hi] mm; missing pixels black."""
    d = d_mm.astype(np.float32)
    x = np.clip((d - lo) / (hi - lo) * 255, 0, 255).astype(np.uint8)
    c = cv2.applyColorMap(x, cv2.COLORMAP_TURBO)
    c[d_mm == 0] = 0
    return cv2.cvtColor(c, cv2.COLOR_BGR2RGB)
