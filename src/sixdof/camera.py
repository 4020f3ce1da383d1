"""Pinhole camera with Brown-Conrady distortion, in the OpenCV frame (x right, y down, z forward).

Pixel convention: pixel (u, v) = (column, row); the centre of the top-left pixel is (0, 0), as in
OpenCV. Depth images hold the z coordinate of the camera frame (not the range along the ray),
metres in ``float`` arrays (0 = no measurement) and millimetres in ``uint16`` arrays (file formats).

Projection of :math:`p = (X, Y, Z)` with :math:`x = X/Z, y = Y/Z, r^2 = x^2 + y^2`:

.. math::
    x_d = x (1 + k_1 r^2 + k_2 r^4 + k_3 r^6) + 2 p_1 x y + p_2 (r^2 + 2 x^2) \\\\
    y_d = y (1 + k_1 r^2 + k_2 r^4 + k_3 r^6) + p_1 (r^2 + 2 y^2) + 2 p_2 x y \\\\
    u = f_x x_d + c_x, \\quad v = f_y y_d + c_y

Back-projection inverts the distortion iteratively (``cv2.undistortPoints`` with a tight stopping criterion).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from .geometry import MM_PER_M, transform_points


@dataclass(frozen=True)
class Intrinsics:
    """Intrinsics of one camera. ``dist`` = (k1, k2, p1, p2, k3), OpenCV order."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    dist: tuple = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))

    def __post_init__(self):
        d = tuple(float(x) for x in self.dist)
        if len(d) < 5:
            d = d + (0.0,) * (5 - len(d))
        if len(d) != 5:
            raise ValueError(f"distortion must be (k1, k2, p1, p2, k3), got {self.dist}")
        object.__setattr__(self, "dist", d)
        if not (self.fx > 0 and self.fy > 0 and self.width > 0 and self.height > 0):
            raise ValueError(f"invalid intrinsics: {self}")

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def has_distortion(self) -> bool:
        return any(abs(x) > 0 for x in self.dist)

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape (height, width)."""
        return (self.height, self.width)

    def principal_point_problem(self, keys=("cx", "cy")) -> str | None:
        """What is wrong with the principal point, or None: each coordinate must lie on the image,
        :math:`-1/2 \\le c_x \\le W - 1/2` (pixel centres at integers). ``keys`` name the two
        coordinates in the caller's file format."""
        for key, c, size in ((keys[0], self.cx, self.width), (keys[1], self.cy, self.height)):
            if not -0.5 <= c <= size - 0.5:
                return f"key '{key}': principal point {c} px outside the {self.width}x{self.height} image"
        return None

    def undistorted(self) -> "Intrinsics":
        return replace(self, dist=(0.0,) * 5)

    def resized(self, width: int, height: int) -> "Intrinsics":
        """Intrinsics of the same camera at another resolution. Pixel centres map as
        :math:`u' + 1/2 = s (u + 1/2)`, so :math:`c' = s (c + 1/2) - 1/2`."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(
            self.fx * sx, self.fy * sy, sx * (self.cx + 0.5) - 0.5, sy * (self.cy + 0.5) - 0.5,
            int(width), int(height), self.dist,
        )

    def cropped(self, u0: float, v0: float, side_px: float, out_size: int) -> "Intrinsics":
        """Pinhole intrinsics of a square window whose top-left pixel edge is at ``(u0, v0)`` and
        whose side is ``side_px`` pixels, resampled to ``out_size`` x ``out_size``. Distortion is
        dropped: a crop is always rendered and compared as a pinhole image."""
        s = out_size / side_px
        return Intrinsics(
            self.fx * s, self.fy * s, s * (self.cx + 0.5 - u0) - 0.5, s * (self.cy + 0.5 - v0) - 0.5,
            int(out_size), int(out_size),
        )

    def to_dict(self) -> dict:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy,
                "width": self.width, "height": self.height, "dist": list(self.dist)}

    @classmethod
    def from_dict(cls, d: dict) -> "Intrinsics":
        try:
            return cls(float(d["fx"]), float(d["fy"]), float(d["cx"]), float(d["cy"]),
                       int(d["width"]), int(d["height"]), tuple(d.get("dist", (0.0,) * 5)))
        except KeyError as exc:
            raise ValueError(f"intrinsics lack the field {exc}") from None


# --------------------------------------------------------------------------------- projection
def distort_normalized(xy, dist) -> np.ndarray:
    """Apply Brown-Conrady distortion to normalised image coordinates (N, 2)."""
    k1, k2, p1, p2, k3 = dist
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def project(points_cam_m, intr: Intrinsics, distort: bool = True):
    """Project camera-frame points (N, 3), metres, to pixels. Returns ``(uv (N, 2), z_m (N,))``;
    points with z <= 0 get NaN pixels."""
    p = np.asarray(points_cam_m, dtype=np.float64).reshape(-1, 3)
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = p[:, :2] / z[:, None]
    if distort and intr.has_distortion:
        xy = distort_normalized(xy, intr.dist)
    uv = np.empty_like(xy)
    uv[:, 0] = intr.fx * xy[:, 0] + intr.cx
    uv[:, 1] = intr.fy * xy[:, 1] + intr.cy
    uv[z <= 0] = np.nan
    return uv, z


def undistort_pixels(uv, intr: Intrinsics) -> np.ndarray:
    """Pixels (N, 2) -> undistorted normalised coordinates (N, 2) (x = X/Z, y = Y/Z)."""
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    if not intr.has_distortion:
        return np.stack([(uv[:, 0] - intr.cx) / intr.fx, (uv[:, 1] - intr.cy) / intr.fy], axis=-1)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
    out = cv2.undistortPoints(uv.reshape(-1, 1, 2), intr.K, np.array(intr.dist), R=None, P=None, criteria=crit)
    return out.reshape(-1, 2)


def backproject(uv, depth_m, intr: Intrinsics) -> np.ndarray:
    """Pixels (N, 2) with z-depths (N,) in metres -> camera-frame points (N, 3), metres."""
    xy = undistort_pixels(uv, intr)
    z = np.asarray(depth_m, dtype=np.float64).reshape(-1)
    return np.concatenate([xy * z[:, None], z[:, None]], axis=-1)


def pixel_grid(intr: Intrinsics) -> np.ndarray:
    """(H, W, 2) array of (u, v) pixel centres."""
    u, v = np.meshgrid(np.arange(intr.width, dtype=np.float64), np.arange(intr.height, dtype=np.float64))
    return np.stack([u, v], axis=-1)


def normalized_rays(intr: Intrinsics) -> np.ndarray:
    """(H, W, 2) undistorted normalised coordinates of every pixel centre."""
    return undistort_pixels(pixel_grid(intr).reshape(-1, 2), intr).reshape(intr.height, intr.width, 2)


def depth_to_points(depth_m, intr: Intrinsics, rays=None):
    """Depth image (H, W) in metres -> ``(points (N, 3) m, pixels (N, 2) as (v, u) int)`` for every
    pixel with depth > 0. ``rays`` (from :func:`normalized_rays`) may be passed to reuse the
    undistortion across frames."""
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.shape != intr.shape:
        raise ValueError(f"depth image {depth.shape} does not match intrinsics {intr.shape}")
    if rays is None:
        rays = normalized_rays(intr)
    vv, uu = np.nonzero(depth > 0)
    z = depth[vv, uu]
    xy = rays[vv, uu] * z[:, None]
    return np.concatenate([xy, z[:, None]], axis=-1), np.stack([vv, uu], axis=-1)


def depth_mm_to_m(depth_mm) -> np.ndarray:
    """uint16 depth in millimetres (0 = missing) -> float32 metres (0 = missing)."""
    d = np.asarray(depth_mm)
    if d.dtype != np.uint16:
        raise TypeError(f"depth in millimetres must be uint16, got {d.dtype}")
    return d.astype(np.float32) / np.float32(MM_PER_M)


def depth_m_to_mm(depth_m) -> np.ndarray:
    """float depth in metres (0 or NaN = missing) -> uint16 millimetres, rounded, clipped to 65.535 m."""
    d = np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0)
    return np.clip(np.rint(d * MM_PER_M), 0, np.iinfo(np.uint16).max).astype(np.uint16)


def register_depth(depth_src_m, intr_src: Intrinsics, intr_dst: Intrinsics, T_src_to_dst,
                   splat_px: int | None = None, rays=None, values=None):
    """Re-project a depth image from a source camera into a destination camera (z-buffered).

    Each valid source pixel is back-projected, moved by ``T_src_to_dst`` and projected into the
    destination image; where several land on one pixel the nearest wins. Because the destination
    may sample the scene more densely than the source (Kinect V2: depth 512x424 to colour), each
    point is splatted on a ``splat_px`` x ``splat_px`` footprint; the default is the ratio of the
    two cameras' focal lengths, rounded up. Returns (H_dst, W_dst) float32 z-depth in metres.

    ``values`` (an (H_src, W_src) array, e.g. a mask) are carried along in the same pass: each
    destination pixel takes the value of the source pixel that won its z-test (0 where none
    landed), and ``(depth, registered values)`` is returned.
    """
    pts, pix = depth_to_points(depth_src_m, intr_src, rays=rays)
    pts = transform_points(T_src_to_dst, pts)
    uv, z = project(pts, intr_dst)
    ok = np.isfinite(uv).all(axis=1) & (z > 0)
    uv, z = uv[ok], z[ok]
    if splat_px is None:
        splat_px = max(1, int(np.ceil(max(intr_dst.fx / intr_src.fx, intr_dst.fy / intr_src.fy) - 1e-9)))
    H, W = intr_dst.shape
    out = np.full(H * W, np.inf)
    offs = np.arange(splat_px) - (splat_px - 1) / 2.0
    idx, zz, src = [], [], []
    for dv in offs:
        for du in offs:
            u = np.rint(uv[:, 0] + du).astype(np.int64)
            v = np.rint(uv[:, 1] + dv).astype(np.int64)
            inside = (u >= 0) & (u < W) & (v >= 0) & (v < H)
            idx.append(v[inside] * W + u[inside])
            zz.append(z[inside])
            src.append(np.nonzero(inside)[0])
    idx, zz = np.concatenate(idx), np.concatenate(zz)
    np.minimum.at(out, idx, zz)
    empty = ~np.isfinite(out)
    out[empty] = 0.0
    depth = out.reshape(H, W).astype(np.float32)
    if values is None:
        return depth
    vals = np.asarray(values)[pix[:, 0], pix[:, 1]][ok]
    win = zz == out[idx]
    reg = np.zeros(H * W, vals.dtype)
    reg[idx[win]] = vals[np.concatenate(src)[win]]
    return depth, reg.reshape(H, W)


def object_crop_window(t_obj_m, width_m: float, margin: float, intr: Intrinsics):
    """Square window for an object-centred crop, as the trackers and the training pairs use (the
    one home of this convention): a fronto-parallel square of side
    :math:`size = w (1 + margin)` (object width ``width_m``, bounding-box ``margin``) at the depth
    of the object origin, centred on the origin's projection. Returns ``(u0, v0, side_px)``
    (top-left pixel edge, side in pixels): :math:`s = f_x \\, size / z`,
    :math:`u_0 = u_c + 1/2 - s/2`."""
    size_m = float(width_m) * (1.0 + float(margin))
    t = np.asarray(t_obj_m, dtype=np.float64).reshape(3)
    if t[2] <= 0:
        raise ValueError(f"object origin behind the camera (z = {t[2]:.3f} m)")
    uv, _ = project(t[None], intr, distort=False)
    uc, vc = uv[0]
    side = intr.fx * size_m / t[2]
    return (uc + 0.5 - side / 2.0, vc + 0.5 - side / 2.0, side)


def crop_image(img, window, out_px: int, fill=0):
    """Nearest-neighbour resampling of the square ``window = (u0, v0, side_px)`` (top-left pixel
    edge and side, full-image pixels, :func:`object_crop_window`) to ``out_px`` x ``out_px``;
    outside the image takes ``fill``. Output pixel (i, j) samples the full-image pixel
    :math:`\\lfloor u_0 + (j + 1/2)\\, s / n \\rfloor`, the same rays as
    :meth:`Intrinsics.cropped`."""
    img = np.asarray(img)
    u0, v0, side = window
    step = side / out_px
    cols = np.floor(u0 + (np.arange(out_px) + 0.5) * step).astype(np.int64)
    rows = np.floor(v0 + (np.arange(out_px) + 0.5) * step).astype(np.int64)
    H, W = img.shape[:2]
    ok_c, ok_r = (cols >= 0) & (cols < W), (rows >= 0) & (rows < H)
    out = np.full((out_px, out_px) + img.shape[2:], fill, dtype=img.dtype)
    out[np.ix_(ok_r, ok_c)] = img[np.ix_(rows[ok_r], cols[ok_c])]
    return out


class PinholeToDistorted:
    """Resample pinhole images (renders) into the image of a camera with lens distortion.

    Each pixel of the distorted image looks along the undistorted ray of its centre; it takes
    the nearest pixel of a pinhole image rendered with ``self.pinhole``, which has the same focal
    lengths and is padded so that every ray falls inside it."""

    def __init__(self, intr: Intrinsics):
        self.intr = intr
        uv = pixel_grid(intr).reshape(-1, 2)
        xy = undistort_pixels(uv, intr)
        u_p = intr.fx * xy[:, 0] + intr.cx
        v_p = intr.fy * xy[:, 1] + intr.cy
        pad = int(np.ceil(max(0, -u_p.min(), u_p.max() - intr.width + 1, -v_p.min(), v_p.max() - intr.height + 1))) + 2
        self.pinhole = Intrinsics(intr.fx, intr.fy, intr.cx + pad, intr.cy + pad, intr.width + 2 * pad, intr.height + 2 * pad)
        self.index = np.rint(v_p + pad).astype(np.int64) * self.pinhole.width + np.rint(u_p + pad).astype(np.int64)
        self.rays = np.column_stack([xy, np.ones(len(xy))]).reshape(intr.height, intr.width, 3).astype(np.float32)
        # where each distorted pixel's ray meets the pinhole image (column, row; pixel centres at integers)
        self.pinhole_uv = np.column_stack([u_p + pad, v_p + pad]).reshape(intr.height, intr.width, 2)

    def fine_window(self, rows: slice, cols: slice, scale: int, margin_px: float):
        """A render ``scale`` times finer than ``self.pinhole`` that covers the rays of the distorted
        pixels ``[rows, cols]`` and ``margin_px`` pinhole pixels around them: ``(intrinsics,
        (r, c))``, ``r``, ``c`` (integer arrays of the window's shape) the fine pixel on each ray.

        A pinhole pixel centre :math:`u` (integer) spans :math:`[u - 1/2, u + 1/2)`; in the fine
        image it is :math:`u_f = s (u + 1/2) - 1/2`, so the fine principal point is
        :math:`s (c + 1/2) - 1/2` minus the window's origin and the focal lengths scale by
        :math:`s`."""
        s = int(scale)
        uv = self.pinhole_uv[rows, cols].reshape(-1, 2) * s + (s - 1) / 2.0
        lo = np.floor(uv.min(axis=0) - margin_px * s).astype(int)
        hi = np.ceil(uv.max(axis=0) + margin_px * s).astype(int) + 1
        p = self.pinhole
        fine = Intrinsics(p.fx * s, p.fy * s, (p.cx + 0.5) * s - 0.5 - lo[0], (p.cy + 0.5) * s - 0.5 - lo[1],
                          int(hi[0] - lo[0]), int(hi[1] - lo[1]))
        shape = self.pinhole_uv[rows, cols].shape[:2]
        c = (np.rint(uv[:, 0]).astype(np.int64) - lo[0]).reshape(shape)
        r = (np.rint(uv[:, 1]).astype(np.int64) - lo[1]).reshape(shape)
        return fine, (r, c)

    def __call__(self, img):
        """A ``self.pinhole`` image (H', W', ...) -> the distorted image (H, W, ...)."""
        flat = img.reshape((-1,) + img.shape[2:])
        return flat[self.index].reshape(self.intr.shape + img.shape[2:])
