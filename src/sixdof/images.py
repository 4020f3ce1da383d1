"""Image files and pictures for people: the one PNG writer (atomic) and the depth colour map of
contact sheets and overlays."""
from __future__ import annotations

import cv2
import numpy as np

from . import atomic


def write_png(path, img, rgb: bool = True, compression: int = 3) -> None:
    """Write ``img`` as PNG, atomically. ``rgb``: a 3-channel image is RGB (converted to OpenCV's
    BGR); single-channel images (8 or 16 bit) are written as they are."""
    try:
        data = encode_png(img, rgb, compression)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    atomic.write_bytes(path, data)


def encode_png(img, rgb: bool = True, compression: int = 3, rle: bool = False) -> bytes:
    """PNG bytes of ``img`` (see :func:`write_png`). ``rle``: zlib's run-length strategy (after
    PNG's row filters): on the frames of a sequence, a quarter faster than the default strategy at
    level 1 and smaller than it at level 3 (scripts/benchmark_sequences.py)."""
    strategy = cv2.IMWRITE_PNG_STRATEGY_RLE if rle else cv2.IMWRITE_PNG_STRATEGY_DEFAULT
    if rgb and img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, compression, cv2.IMWRITE_PNG_STRATEGY, strategy])
    if not ok:
        raise ValueError(f"cannot encode a {img.dtype} {img.shape} image as PNG")
    return buf.tobytes()


class PngFolderWriter:
    """PNGs written into a folder that is itself written atomically (no per-file rename needed):
    encoded by ``threads`` worker threads (OpenCV's encoder releases the GIL), written in the
    order given. Use as a context manager; leaving it waits for every file and raises the first
    error."""

    def __init__(self, threads: int = 2, compression: int = 1, rle: bool = True):
        from concurrent.futures import ThreadPoolExecutor

        self.compression, self.rle = int(compression), bool(rle)
        self.pool = ThreadPoolExecutor(max(1, int(threads)))
        self.futures = []

    def _write(self, path, img, rgb):
        with open(path, "wb") as fh:
            fh.write(encode_png(img, rgb, self.compression, self.rle))

    def put(self, path, img, rgb: bool = True) -> None:
        self.futures.append(self.pool.submit(self._write, path, np.ascontiguousarray(img), rgb))
        if len(self.futures) > 64:  # bound the frames held in memory
            self.futures.pop(0).result()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        try:
            for f in self.futures:
                f.result()
        finally:
            self.pool.shutdown(wait=True, cancel_futures=True)
        return False


def colourise_depth(d_mm, lo=400, hi=2500):
    """uint16 depth (mm) -> RGB with the turbo colour map over [lo, hi] mm; missing pixels black."""
    d = d_mm.astype(np.float32)
    x = np.clip((d - lo) / (hi - lo) * 255, 0, 255).astype(np.uint8)
    c = cv2.applyColorMap(x, cv2.COLORMAP_TURBO)
    c[d_mm == 0] = 0
    return cv2.cvtColor(c, cv2.COLOR_BGR2RGB)
