"""Synthetic training pairs for render-and-compare trackers (Garon & Lalonde 2017; Garon et al. 2018).

A pair is two RGB-D crops of one object and the pose change between them:

- pose A: a camera on a sphere around the object (radius ``radius_m``), looking at its origin,
  with a random roll;
- pose B = :func:`sixdof.geometry.apply_pose_change` (A, dt, r) with (dt, r) from a sampler
  (:func:`sample_pose_changes`);
- image A (``x_pred``): the render at A, lit by the default light;
- image B (``x_obs``): the render at B with a random light, then augmented as an observation
  (background, hand-shaped occluder, colour jitter, noise, blur, Kinect depth resolution);
- both crops use the window of pose A (:func:`sixdof.camera.object_crop_window`): a square of
  side ``width x (1 + margin)`` at the depth of A's origin, which is all a tracker knows;
- depth channels are made relative to A's origin depth (:func:`relative_depth`);
- label: ``(dt / Dt, r / Dr)``, dt in metres (camera frame), r the axis-angle in radians.

Crops are rendered many at a time (:meth:`sixdof.render.Renderer.render_tiles`) and shaded per
tile (:func:`shade`); several processes share a dataset, each writing whole chunks of a zarr store
(layout in docs/training_pairs.md). Channel statistics are exact sums over every pixel.
"""
from __future__ import annotations

import multiprocessing as mp
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from . import atomic
from .camera import Intrinsics, object_crop_window
from .geometry import apply_pose_change, inverse, look_at, make_pose, mm_to_m
from .render import Light, current_renderer, select_platform
from .sequences import chunk_file_counts

FORMAT = "sixdof-pairs"
FORMAT_VERSION = 2      # 2: mask_b, the object's pixels in image B (before occluders)
FAR_M = 0.5             # relative depth of missing pixels, and the clip range of relative depth
CHANNELS = ("a_r", "a_g", "a_b", "a_depth", "b_r", "b_g", "b_b", "b_depth")
SAMPLERS = ("paper", "release", "uniform2017")
# the synthetic camera of the release (REFERENCE.md): 640 x 480, f = 525
SYNTH_CAMERA = Intrinsics(525.0, 525.0, 319.5, 239.5, 640, 480)
# image A's light: the renderer's default light (sixdof.render.Light), for shade()
DEFAULT_LIGHT = asdict(Light())


def _synth_defaults() -> tuple[dict, dict]:
    """The ``synth`` section's defaults and its ``augment`` defaults, from the config schema
    (their one home)."""
    from .formats import schema

    props = schema("config")["properties"]["synth"]["properties"]
    return ({k: v.get("default") for k, v in props.items()},
            {k: v["default"] for k, v in props["augment"]["properties"].items()})


_SYNTH, _AUGMENT = _synth_defaults()


@dataclass
class PairSpec:
    """Everything that defines a pair dataset (stored with it and with the models trained on it).
    Defaults are the config schema's (``synth``: ``crop_px``, ``dt_mm``, ``dr_deg``, ``sampler``,
    ``margin``, ``radius_m``, ``augment``, each described there)."""

    crop_px: int = _SYNTH["crop_px"]
    dt_m: float = float(mm_to_m(_SYNTH["dt_mm"]))
    dr_deg: float = float(_SYNTH["dr_deg"])
    sampler: str = _SYNTH["sampler"]
    margin: float = _SYNTH["margin"]
    radius_m: tuple = tuple(_SYNTH["radius_m"])
    augment: dict = field(default_factory=lambda: dict(_AUGMENT))

    def __post_init__(self):
        if self.sampler not in SAMPLERS:
            raise ValueError(f"unknown pose-change sampler {self.sampler!r}; choose one of {SAMPLERS}")
        if self.crop_px < 8 or self.dt_m <= 0 or self.dr_deg <= 0:
            raise ValueError(f"invalid pair spec: crop {self.crop_px} px, Dt {self.dt_m} m, Dr {self.dr_deg} deg")
        self.radius_m = tuple(float(r) for r in self.radius_m)

    @property
    def dr_rad(self) -> float:
        return float(np.deg2rad(self.dr_deg))

    def to_dict(self) -> dict:
        return asdict(self) | {"radius_m": list(self.radius_m)}


# ------------------------------------------------------------------------------ sampling
def sample_directions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Unit vectors uniform on the sphere, as the paper samples them: azimuth
    :math:`\\theta \\sim U(-\\pi, \\pi)`, polar angle :math:`\\phi = \\arccos(x)`, :math:`x \\sim U(-1, 1)`."""
    theta = rng.uniform(-np.pi, np.pi, n)
    phi = np.arccos(rng.uniform(-1.0, 1.0, n))
    return np.column_stack([np.sin(phi) * np.cos(theta), np.sin(phi) * np.sin(theta), np.cos(phi)])


def _truncated_normal(rng, n, sigma, bound):
    out = rng.normal(0.0, sigma, n)
    bad = np.abs(out) > bound
    while bad.any():
        out[bad] = rng.normal(0.0, sigma, int(bad.sum()))
        bad = np.abs(out) > bound
    return out


def sample_pose_changes(rng: np.random.Generator, n: int, dt_m: float, dr_rad: float, sampler: str = "paper"):
    """``(dt (n, 3) m, rotvec (n, 3) rad)`` of ``n`` random pose changes.

    - ``paper`` (Garon et al. 2018): a direction uniform on the sphere times a magnitude
      :math:`m_t \\sim N(0, \\Delta t)`; a rotation axis uniform on the sphere and an angle
      :math:`m_r \\sim N(0, \\Delta r)`;
    - ``release``: the same with magnitudes :math:`N(0, D / 2)` truncated at :math:`|m| \\le D`,
      as the authors' released code does;
    - ``uniform2017`` (Garon & Lalonde 2017): each translation component :math:`U(-\\Delta t, \\Delta t)`
      and each Euler angle (xyz) :math:`U(-\\Delta r, \\Delta r)`.
    """
    if sampler == "paper":
        mt, mr = rng.normal(0.0, dt_m, n), rng.normal(0.0, dr_rad, n)
    elif sampler == "release":
        mt, mr = _truncated_normal(rng, n, dt_m / 2, dt_m), _truncated_normal(rng, n, dr_rad / 2, dr_rad)
    elif sampler == "uniform2017":
        dt = rng.uniform(-dt_m, dt_m, (n, 3))
        rv = Rotation.from_euler("xyz", rng.uniform(-dr_rad, dr_rad, (n, 3))).as_rotvec()
        return dt, rv
    else:
        raise ValueError(f"unknown pose-change sampler {sampler!r}; choose one of {SAMPLERS}")
    return sample_directions(rng, n) * mt[:, None], sample_directions(rng, n) * mr[:, None]


def sphere_poses(rng: np.random.Generator, n: int, radius_m=(0.4, 1.5)) -> np.ndarray:
    """``(n, 4, 4)`` object-to-camera poses: the camera at a uniform direction and a radius
    :math:`U(r_0, r_1)` around the object's origin, looking at it, rolled by :math:`U(-\\pi, \\pi)`."""
    dirs = sample_directions(rng, n)
    radii = rng.uniform(radius_m[0], radius_m[1], n)
    roll = rng.uniform(-np.pi, np.pi, n)
    out = np.empty((n, 4, 4))
    for i in range(n):
        up = (0.0, 0.0, 1.0) if abs(dirs[i, 2]) < 0.95 else (1.0, 0.0, 0.0)
        T_cam_to_obj = look_at(dirs[i] * radii[i], np.zeros(3), up)
        R_roll = make_pose(Rotation.from_rotvec([0.0, 0.0, roll[i]]).as_matrix())
        out[i] = R_roll @ inverse(T_cam_to_obj)
    return out


def encode_labels(dt_m, rotvec_rad, spec_dt_m: float, spec_dr_rad: float) -> np.ndarray:
    """Network targets ``(n, 6) float32``: translation / Dt and axis-angle / Dr."""
    return np.concatenate([np.asarray(dt_m) / spec_dt_m, np.asarray(rotvec_rad) / spec_dr_rad], axis=-1).astype(np.float32)


def decode_labels(y, spec_dt_m: float, spec_dr_rad: float):
    """The inverse of :func:`encode_labels`: ``(dt_m, rotvec_rad)``."""
    y = np.asarray(y, dtype=np.float64)
    return y[..., :3] * spec_dt_m, y[..., 3:] * spec_dr_rad


# ------------------------------------------------------------------------------- images
def relative_depth(depth_m, z_centre_m) -> np.ndarray:
    """Depth relative to the object's origin, :math:`clip(z - z_c, -F, F)` with ``F = FAR_M``;
    missing pixels (0) take ``+F`` (far). float32 metres; ``z_centre_m`` broadcasts."""
    d = np.asarray(depth_m, dtype=np.float32)
    zc = np.asarray(z_centre_m, dtype=np.float32)
    return np.where(d > 0, np.clip(d - zc, -FAR_M, FAR_M), np.float32(FAR_M)).astype(np.float32)


def _intrinsic_arrays(intr, n_dims: int):
    """fx, fy, cx, cy of one :class:`Intrinsics` or a list of them (one per leading index),
    shaped to broadcast against (..., H, W)."""
    intrs = [intr] if isinstance(intr, Intrinsics) else list(intr)
    k = np.array([[c.fx, c.fy, c.cx, c.cy] for c in intrs], np.float32)
    shape = (-1,) + (1,) * 2 if n_dims == 3 else (1, 1)
    return [k[:, j].reshape(shape) if n_dims == 3 else k[0, j] for j in range(4)]


def _pixel_rays(shape, intr):
    """The pinhole ray of every pixel centre, :math:`((u - c_x)/f_x, (v - c_y)/f_y)`, shaped to
    broadcast against an image (H, W) or a batch (N, H, W) with one :class:`Intrinsics` per image
    (crops are undistorted: no distortion model)."""
    fx, fy, cx, cy = _intrinsic_arrays(intr, len(shape))
    H, W = shape[-2:]
    u, v = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
    return (u - cx) / fx, (v - cy) / fy


def _max3x3(z):
    """3 x 3 maximum filter over the last two axes (edges replicated): a grey-level dilation
    (exact, so the same as taking the maximum of the nine shifted copies)."""
    z = np.asarray(z, np.float32)
    k = np.ones((3, 3), np.uint8)
    flat = z.reshape((-1,) + z.shape[-2:])
    out = np.empty_like(flat)
    for i, img in enumerate(flat):
        out[i] = cv2.dilate(img, k, borderType=cv2.BORDER_REPLICATE)
    return out.reshape(z.shape)


def _gradient(f, axis: int):
    """:func:`numpy.gradient` of ``f`` along ``axis`` (unit spacing): central differences
    :math:`(f_{i+1} - f_{i-1}) / 2` inside, one-sided differences at the two ends."""
    f = np.moveaxis(f, axis, -1)
    g = np.empty_like(f)
    g[..., 1:-1] = (f[..., 2:] - f[..., :-2]) / 2.0
    g[..., 0] = f[..., 1] - f[..., 0]
    g[..., -1] = f[..., -1] - f[..., -2]
    return np.moveaxis(g, -1, axis)


def depth_normals(depth_m, intr, where=None) -> np.ndarray:
    """Unit surface normals (..., H, W, 3) in the camera frame, facing the camera, from rendered
    z-depth (H, W) or a batch (N, H, W) with one :class:`Intrinsics` per image:
    :math:`n \\propto \\partial_u P \\times \\partial_v P` with
    :math:`P = z\\,((u - c_x)/f_x, (v - c_y)/f_y, 1)`. Background pixels are filled from their
    neighbours first so that silhouettes keep one-sided differences. The derivatives are
    :func:`numpy.gradient`'s, per coordinate plane. ``where`` (a boolean mask of the depth's
    shape): the normals (K, 3) of those pixels only, in ``np.nonzero`` order."""
    z = np.asarray(depth_m, dtype=np.float32)
    filled = np.where(z > 0, z, _max3x3(z))
    x, y = _pixel_rays(z.shape, intr)
    P = (x * filled, y * filled, filled)
    du = [_gradient(c, -1) for c in P]
    dv = [_gradient(c, -2) for c in P]
    if where is not None:
        P, du, dv = ([c[where] for c in q] for q in (P, du, dv))
    n = np.stack([du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2], du[0] * dv[1] - du[1] * dv[0]], axis=-1)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    n = np.where(norm > 0, n / np.maximum(norm, 1e-12), np.array([0.0, 0.0, -1.0], np.float32))
    flip = (n[..., 0] * P[0] + n[..., 1] * P[1] + n[..., 2] * P[2]) > 0   # face the camera (n . P < 0)
    n[flip] = -n[flip]
    return n.astype(np.float32)


def srgb_to_linear(x):
    """The sRGB decoding curve on values in [0, 1]: :math:`x / 12.92` below 0.04045, else
    :math:`((x + 0.055) / 1.055)^{2.4}` (as pyrender's shader decodes textures)."""
    x = np.asarray(x, np.float32)
    return np.where(x < 0.04045, x / np.float32(12.92), ((x + np.float32(0.055)) / np.float32(1.055)) ** np.float32(2.4))


# 8-bit levels as values in [0, 1], and their sRGB decoding (the same float32 arithmetic as
# decoding an image, by table look-up)
_LEVELS = np.arange(256, dtype=np.float32) / np.float32(255.0)
_SRGB_LINEAR = srgb_to_linear(_LEVELS)


def view_directions(depth_m, intr, where=None) -> np.ndarray:
    """Unit vectors (..., H, W, 3) from each pixel's surface point towards the camera,
    :math:`-((u - c_x)/f_x, (v - c_y)/f_y, 1) / |\\cdot|`, for one image or a batch
    (:func:`depth_normals`'s conventions). ``where`` (a boolean mask of the depth's shape): the
    vectors (K, 3) of those pixels only, in ``np.nonzero`` order."""
    depth_m = np.asarray(depth_m)
    x, y = _pixel_rays(depth_m.shape, intr)
    one = np.ones(depth_m.shape, np.float32)
    x, y = x * one, y * one
    if where is not None:
        x, y, one = x[where], y[where], one[where]
    view = -np.stack([x, y, one], axis=-1)
    return view / np.linalg.norm(view, axis=-1, keepdims=True)


def _dot(a, b):
    """Dot products over the last axis (of size 3)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def surface_pixels(depth_m, intr) -> dict:
    """The rendered surface's pixels (depth > 0) of one image (H, W) or a batch (N, H, W) with
    one :class:`Intrinsics` per image, for shading: ``fg`` the mask, ``img`` each pixel's image
    (``np.nonzero`` order; 0 for one image), ``normals`` (K, 3) (:func:`depth_normals`) and
    ``view`` (K, 3) (:func:`view_directions`) there. The geometry of image B of a pair, computed
    once for its shading and its Kinect holes."""
    depth_m = np.asarray(depth_m)
    fg = depth_m > 0
    img = np.nonzero(fg)[0] if depth_m.ndim == 3 else np.zeros(int(fg.sum()), np.intp)
    return {"fg": fg, "img": img, "normals": depth_normals(depth_m, intr, where=fg),
            "view": view_directions(depth_m, intr, where=fg)}


def cos_incidence(depth_m, intr, surface=None) -> np.ndarray:
    """:math:`|n \\cdot v|` per pixel (1 facing the camera, 0 grazing) of rendered z-depth.
    ``surface``: :func:`surface_pixels` of it, when already computed; then only the surface's
    pixels are computed, and the others are 0."""
    if surface is None:
        return np.abs(_dot(depth_normals(depth_m, intr), view_directions(depth_m, intr)))
    out = np.zeros(np.shape(depth_m), np.float32)
    out[surface["fg"]] = np.abs(_dot(surface["normals"], surface["view"]))
    return out


def shade(albedo, depth_m, intr, direction_cam=(0.0, 0.3, 1.0), intensity=3.0, ambient=0.35,
          color=(1.0, 1.0, 1.0), srgb: bool = True, surface=None) -> np.ndarray:
    """The lit colour pyrender gives the project's material (:data:`sixdof.render.MATERIAL_ROUGHNESS`,
    a rough dielectric) under one directional light along ``direction_cam`` plus ambient, computed
    from an unlit render (:meth:`sixdof.render.Renderer.render_tiles`).

    With :math:`n` the surface normal (:func:`depth_normals`), :math:`v` towards the camera,
    :math:`l` towards the light, :math:`h = (l + v) / |l + v|`, roughness :math:`r`, base colour
    :math:`b`: Fresnel :math:`F = f_0 + (1 - f_0)(1 - v\\cdot h)^5` with :math:`f_0 = 0.04`,
    Smith :math:`G = g(n\\cdot v)\\,g(n\\cdot l)`, :math:`g(x) = x / (x (1 - k) + k)`,
    :math:`k = (r + 1)^2 / 8`, GGX :math:`D = a^2 / (\\pi ((n\\cdot h)^2 (a^2 - 1) + 1)^2)`,
    :math:`a = r^2`, and

    .. math:: c = k_a b + I\\,(n\\cdot l)\\left[(1 - F)\\,\\frac{0.96\\,b}{\\pi} + \\frac{F G D}{4 (n\\cdot l)(n\\cdot v) + 0.001}\\right],
              \\qquad out = \\min(1, c^{1/2.2}).

    ``srgb`` (:meth:`sixdof.render.Renderer.albedo_is_srgb`): the albedo is a texture, decoded
    with :func:`srgb_to_linear` as :math:`b`; otherwise it is vertex colours :math:`\\rho`, which
    pyrender multiplies in after lighting a white base (:math:`c = \\rho\\, c_{b=1}`).
    One image (H, W, 3) or a batch (N, H, W, 3) with per-image intrinsics and, optionally, per-image
    lights (``direction_cam`` (N, 3), ``intensity`` and ``ambient`` (N,), ``color`` (N, 3)).
    uint8; background pixels stay 0 (only the surface's pixels are computed). ``surface``:
    :func:`surface_pixels` of ``depth_m``, when already computed."""
    from .render import MATERIAL_ROUGHNESS

    depth_m = np.asarray(depth_m)
    batch = depth_m.ndim == 3
    sp = surface_pixels(depth_m, intr) if surface is None else surface
    fg, img, n, view = sp["fg"], sp["img"], sp["normals"], sp["view"]

    def per_pixel(value, width):
        """A light parameter, one for all images or one per image, at each lit pixel."""
        v = np.asarray(value, np.float32)
        if batch and v.ndim == (2 if width else 1):
            return v[img]
        return np.broadcast_to(v, (len(img), 3) if width else (len(img),))

    d = np.asarray(direction_cam, dtype=np.float32)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    l = -per_pixel(d, True)                                            # towards the light
    h = view + l
    h /= np.maximum(np.sqrt(_dot(h, h)), 1e-12)[..., None]
    nl = np.clip(_dot(n, l), 0.001, 1.0)
    nv = np.clip(np.abs(_dot(n, view)), 0.001, 1.0)
    nh = np.clip(_dot(n, h), 0.0, 1.0)
    vh = np.clip(_dot(view, h), 0.0, 1.0)
    r = np.float32(MATERIAL_ROUGHNESS)
    F = 0.04 + 0.96 * (1.0 - vh) ** 5
    k = (r + 1.0) ** 2 / 8.0
    G = nv / (nv * (1.0 - k) + k) * nl / (nl * (1.0 - k) + k)
    a2 = (r * r) ** 2
    D = a2 / (np.pi * (nh * nh * (a2 - 1.0) + 1.0) ** 2)
    spec = F * G * D / (4.0 * nl * nv + 0.001)

    amb, inten, col = per_pixel(ambient, False), per_pixel(intensity, False), per_pixel(color, True)
    albedo = np.asarray(albedo)
    if albedo.dtype == np.uint8:              # 8-bit levels: the decoded values by table look-up
        alb = (_SRGB_LINEAR if srgb else _LEVELS)[albedo[fg]]
    else:
        alb = np.asarray(albedo, np.float32)[fg] / np.float32(255.0)
        alb = srgb_to_linear(alb) if srgb else alb
    radiance = (inten * nl)[..., None] * col
    if srgb:
        c = amb[..., None] * alb + radiance * ((1.0 - F)[..., None] * np.float32(0.96 / np.pi) * alb + spec[..., None])
    else:
        c = alb * (amb[..., None] + radiance * ((1.0 - F) * np.float32(0.96 / np.pi) + spec)[..., None])
    lit = np.rint(np.minimum(np.maximum(c, 0.0) ** np.float32(1.0 / 2.2), 1.0) * np.float32(255.0))
    out = np.zeros(depth_m.shape + (3,), np.uint8)
    out[fg] = lit.astype(np.uint8)
    return out


def random_lights(rng, n: int) -> dict:
    """``n`` random directional lights from the camera's side of the object, with random strength,
    ambient and a slight tint (arrays for :func:`shade`)."""
    d = sample_directions(rng, n)
    d[:, 2] = np.abs(d[:, 2]) + 0.2
    return {"direction_cam": d, "intensity": rng.uniform(1.5, 4.5, n), "ambient": rng.uniform(0.15, 0.6, n),
            "color": rng.uniform(0.85, 1.0, (n, 3))}


def random_light(rng) -> dict:
    """One random light (:func:`random_lights`)."""
    L = random_lights(rng, 1)
    return {"direction_cam": tuple(L["direction_cam"][0]), "intensity": float(L["intensity"][0]),
            "ambient": float(L["ambient"][0]), "color": tuple(L["color"][0])}


def crop_windows(poses, width_m: float, margin: float, intr: Intrinsics, out_px: int) -> list:
    """The crop intrinsics of each pose's window (:func:`sixdof.camera.object_crop_window`)."""
    return [intr.cropped(*object_crop_window(T[:3, 3], width_m, margin, intr), out_px) for T in poses]


def kinect_depth_resolution(depth, crop: Intrinsics, kinect_fx: float):
    """Resample a crop's depth to the angular resolution of the Kinect V2 depth camera: when the
    crop samples more densely (:math:`f_{crop} > f_{kinect}`), average-free nearest-neighbour
    down-sampling by :math:`f_{crop} / f_{kinect}` and back (a depth sensor does not blend)."""
    k = crop.fx / kinect_fx
    if k <= 1.0:
        return depth
    S = depth.shape[0]
    small = max(2, int(round(S / k)))
    d = cv2.resize(depth, (small, small), interpolation=cv2.INTER_NEAREST)
    return cv2.resize(d, (S, S), interpolation=cv2.INTER_NEAREST)


class Backgrounds:
    """Aligned RGB-D frames (colour uint8, depth metres) to composite behind renders: random square
    crops, their depth shifted behind the object."""

    def __init__(self, rgb, depth_m):
        self.rgb, self.depth = np.asarray(rgb), np.asarray(depth_m, dtype=np.float32)
        if self.rgb.ndim != 4 or self.depth.shape != self.rgb.shape[:3] or len(self.rgb) == 0:
            raise ValueError(f"backgrounds: need (K, H, W, 3) colour and (K, H, W) depth, got {self.rgb.shape} and {self.depth.shape}")

    @classmethod
    def load(cls, path):
        path = Path(path)
        try:
            with np.load(path) as f:
                return cls(f["rgb"], f["depth_m"])
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"{path}: not a backgrounds file (rgb, depth_m): {exc}") from None

    def sample(self, rng, S: int):
        """``(rgb (S, S, 3) uint8, depth relative to its median, float32 m; 0 = missing)``."""
        k = int(rng.integers(len(self.rgb)))
        H, W = self.depth.shape[1:]
        side = int(rng.integers(min(H, W) // 4, min(H, W) + 1))
        r0, c0 = int(rng.integers(0, H - side + 1)), int(rng.integers(0, W - side + 1))
        rgb = cv2.resize(self.rgb[k, r0:r0 + side, c0:c0 + side], (S, S), interpolation=cv2.INTER_AREA)
        d = cv2.resize(self.depth[k, r0:r0 + side, c0:c0 + side], (S, S), interpolation=cv2.INTER_NEAREST)
        valid = d > 0
        if valid.any():
            d = np.where(valid, d - np.median(d[valid]), 0.0)
        return rgb, d.astype(np.float32), valid


class HandSprites:
    """A bank of rendered hand-and-forearm crops (the simulator's hand mesh) at random orientations,
    each shaded under ``lights`` random lights (:func:`random_lights`), pasted as occluders in
    front of the object (:meth:`paste`). :meth:`save` / :meth:`load` keep a bank in a ``.npz``
    file (``rgb`` (n, lights, S, S, 3) uint8, ``depth`` (n, S, S) float32 m relative to the palm,
    ``mask`` (n, S, S) bool), for the fine-tuning hands (:func:`hold_batch`)."""

    def __init__(self, renderer, rng, n: int = 24, S: int = 64, lights: int = 4):
        from .scene import hand

        if not renderer.has_mesh("synth_hand"):
            renderer.add_mesh("synth_hand", hand())
        poses = np.stack([make_pose(Rotation.random(rng=rng).as_matrix(), [0.0, 0.0, 0.5]) for _ in range(n)])
        crops = crop_windows(poses, 0.22, 0.0, SYNTH_CAMERA, S)
        albedo, depth, self.mask = renderer.render_tiles("synth_hand", poses, crops)
        srgb = renderer.albedo_is_srgb("synth_hand")
        L = random_lights(rng, n * lights)
        rep = np.repeat(np.arange(n), lights)
        self.rgb = shade(albedo[rep], depth[rep], [crops[i] for i in rep], srgb=srgb, **L).reshape(n, lights, S, S, 3)
        self.depth = np.where(self.mask, depth - 0.5, 0.0).astype(np.float32)  # relative to the palm

    def save(self, path) -> None:
        """Write the bank to ``path`` (``.npz``, atomically)."""
        with atomic.atomic_path(path) as tmp:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, rgb=self.rgb, depth=self.depth, mask=self.mask)

    @classmethod
    def load(cls, path):
        """A bank written by :meth:`save`; ``ValueError`` naming the file when it is not one."""
        path = Path(path)
        try:
            with np.load(path) as f:
                rgb, depth, mask = f["rgb"], f["depth"], f["mask"].astype(bool)
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"{path}: not a hand-sprite bank (rgb, depth, mask): {exc}") from None
        n, S = len(mask), mask.shape[-1]
        if rgb.shape[:1] + rgb.shape[2:] != (n, S, S, 3) or depth.shape != mask.shape or mask.shape[1:] != (S, S) or n == 0:
            raise ValueError(f"{path}: inconsistent hand-sprite bank: rgb {rgb.shape}, depth {depth.shape}, mask {mask.shape}")
        bank = cls.__new__(cls)
        bank.rgb, bank.depth, bank.mask = rgb, depth.astype(np.float32), mask
        return bank

    @property
    def size_px(self) -> int:
        return int(self.mask.shape[-1])

    def paste(self, rng, rgb, rel_depth, palm_m=(0.05, FAR_M)):
        """Paste one random hand over ``rgb`` / ``rel_depth`` (relative to the object), in place:
        scaled to :math:`U(0.4, 1) S`, centred on a uniform pixel, its palm
        :math:`U(palm\\_m)` in front of the object's origin (default 50-500 mm); a hand pixel
        replaces only what lies behind it."""
        S = rgb.shape[0]
        k = int(rng.integers(len(self.mask)))
        size = int(rng.uniform(0.4, 1.0) * S)
        col = cv2.resize(self.rgb[k, int(rng.integers(self.rgb.shape[1]))], (size, size), interpolation=cv2.INTER_NEAREST)
        dep = cv2.resize(self.depth[k], (size, size), interpolation=cv2.INTER_NEAREST)
        msk = cv2.resize(self.mask[k].astype(np.uint8), (size, size), interpolation=cv2.INTER_NEAREST).astype(bool)
        dep = dep - rng.uniform(*palm_m)                          # the palm in front of the object
        cy, cx = rng.integers(0, S, 2)
        r0, c0 = cy - size // 2, cx - size // 2
        rs, cs = slice(max(0, r0), min(S, r0 + size)), slice(max(0, c0), min(S, c0 + size))
        ss = (slice(rs.start - r0, rs.stop - r0), slice(cs.start - c0, cs.stop - c0))
        m = msk[ss] & (dep[ss] < rel_depth[rs, cs])
        rgb[rs, cs][m] = col[ss][m]
        rel_depth[rs, cs][m] = np.clip(dep[ss][m], -FAR_M, FAR_M)


# Missing depth on the object in the packaged sequences (Kinect V2 depth registered to colour,
# markers removed), measured on the tracker's crops at the ground-truth pose (48 px crops of
# dragon and lego, stability, occlusion and interaction, every third frame):
# - the object pixels within 2 px of its silhouette lose 21-26 % (flying pixels dropped,
#   registration shadows);
# - interior pixels facing the camera 3-8 % (resampling gaps of the registration), rising to 27 %
#   at 75-90 deg incidence;
# - a third to a half of the missing pixels are isolated, the others in small clusters.
# The model below has that shape (edge band, base, linear rise from 60 to 90 deg); its three rates
# are the measured ones times 1.6, the factor that brings the pooled hole rate of the pairs
# (pose A anywhere 0.4-1.5 m away) to the captures' 20.5-22.5 % (results/reports/pairs_vs_captures.md).
KINECT_HOLES = {"edge": 0.35, "base": 0.08, "grazing": 0.48}
# the near background (augment near_background): a surface 0-100 mm behind the object's origin,
# its depth range compressed to 10-50 % (a table top, a box side); otherwise 100-500 mm behind
NEAR_HI = 0.10


def kinect_holes(rng, rel_depth, mask, cos_incidence, scale: float = 1.0) -> np.ndarray:
    """Remove depth (set ``FAR_M``) on the object's pixels ``mask`` as the registered Kinect V2
    depth of the captures loses it (:data:`KINECT_HOLES`, each rate times ``scale``): a pixel
    within 2 px of the silhouette with probability ``edge``, any other with
    ``base + grazing * clip((theta - 60) / 30, 0, 1)`` for its incidence angle
    :math:`\\theta = \\arccos(|n \\cdot v|)` (``cos_incidence``, per pixel). Half of the removals
    are single pixels, half 2 x 2 blocks (with a quarter of the probability, the same share of
    pixels). Returns a new array."""
    m = np.asarray(mask, bool)
    if scale <= 0 or not m.any():
        return rel_depth
    inner = cv2.erode(m.astype(np.uint8), np.ones((5, 5), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    theta = np.degrees(np.arccos(np.clip(np.asarray(cos_incidence, np.float32), 0.0, 1.0)))
    h = KINECT_HOLES
    p = np.where(inner, h["base"] + h["grazing"] * np.clip((theta - 60.0) / 30.0, 0.0, 1.0), h["edge"]) * scale
    single = rng.random(m.shape) < p / 2
    start = rng.random(m.shape) < p / 8                         # top-left corners of 2 x 2 blocks
    blocks = start.copy()
    blocks[1:, :] |= start[:-1, :]
    blocks[:, 1:] |= start[:, :-1]
    blocks[1:, 1:] |= start[:-1, :-1]
    out = np.array(rel_depth, dtype=np.float32, copy=True)
    out[(single | blocks) & m] = FAR_M
    return out


def edge_occluder(rng, rgb, rel_depth, mask, fraction: float, texture=None) -> bool:
    """Cover ``fraction`` of the object's pixels ``mask`` with a straight-edged board in front of
    it, in place: a random edge direction :math:`u = (\\cos\\theta, \\sin\\theta)`,
    :math:`\\theta \\sim U(0, 2\\pi)`; every pixel :math:`x` with :math:`x \\cdot u \\ge q`, where
    :math:`q` is the ``1 - fraction`` quantile of :math:`x \\cdot u` over the object's pixels, takes
    the board: a plane :math:`U(20, 300)` mm in front of the object's nearest pixel (clipped to
    :math:`-F`, ``FAR_M``), tilted by up to 0.5 mm per pixel, and the colour of ``texture`` (an
    ``(S, S, 3)`` uint8 image, e.g. another pair's observation) or a flat random colour with
    noise. The occlusion scenario's panel (:func:`sixdof.scene.panel`) covers 15-75 % of the object
    this way; the hand sprites of the pairs cover a median 11 %. Returns whether it was pasted (an
    object of fewer than 10 pixels is left alone)."""
    m = np.asarray(mask, bool)
    if m.sum() < 10 or fraction <= 0:
        return False
    S0, S1 = m.shape
    theta = rng.uniform(0.0, 2.0 * np.pi)
    rr, cc = np.mgrid[0:S0, 0:S1].astype(np.float32)
    proj = cc * np.cos(theta) + rr * np.sin(theta)
    q = np.quantile(proj[m], 1.0 - min(float(fraction), 1.0))
    board = proj >= q
    front = float(np.min(rel_depth[m]))
    tilt = rng.uniform(-0.0005, 0.0005, 2)
    depth = front - rng.uniform(0.02, 0.3) - np.abs(tilt).sum() * max(S0, S1) / 2 \
        + tilt[0] * (cc - S1 / 2) + tilt[1] * (rr - S0 / 2)
    rel_depth[board] = np.clip(depth[board], -FAR_M, FAR_M)
    if texture is not None:
        rgb[board] = np.asarray(texture)[board]
    else:
        colour = rng.uniform(0, 255, 3)
        rgb[board] = np.clip(colour + rng.normal(0, 12, (int(board.sum()), 3)), 0, 255).astype(np.uint8)
    return True


def occlude_batch(rng, batch: dict, probability: float, max_fraction: float) -> int:
    """:func:`edge_occluder` on image B of each pair of a training batch (``rgb_b``, ``depth_b``,
    ``mask_b``), in place, with ``probability``, covering :math:`U(0, max\\_fraction)` of the object;
    the board shows the next pair's observation or a flat colour, one or the other with equal
    chance. Returns the number of pairs occluded."""
    n, count = len(batch["rgb_b"]), 0
    for i in range(n):
        if rng.random() >= probability:
            continue
        texture = batch["rgb_b"][(i + 1) % n] if (n > 1 and rng.random() < 0.5) else None   # another row: no alias
        rgb, depth = batch["rgb_b"][i], batch["depth_b"][i].astype(np.float32)
        if edge_occluder(rng, rgb, depth, batch["mask_b"][i], rng.uniform(0.0, max_fraction), texture):
            batch["depth_b"][i] = depth
            count += 1
    return count


def stored_pair_poses(group, idx):
    """``(T_a, T_b)`` (n, 4, 4) float64 of the pairs ``idx`` of an open pair store: pose A as
    stored, pose B = :func:`sixdof.geometry.apply_pose_change` (A, stored delta)."""
    T_a = group["T_a"][idx].astype(np.float64)
    delta = group["delta"][idx].astype(np.float64)
    return T_a, apply_pose_change(T_a, delta[:, :3], delta[:, 3:])


def pair_mesh_renderer(mesh_path, crop_px: int):
    """``(renderer, key)``: the process's crop renderer with the object's crop mesh at ``crop_px``
    (the mesh the pairs are drawn with), uploaded once."""
    from .meshes import crop_mesh, load_mesh
    from .render import crop_renderer

    r, key = crop_renderer(), f"pairs:{mesh_path}@{int(crop_px)}"
    if not r.has_mesh(key):
        r.add_mesh(key, crop_mesh(load_mesh(mesh_path), int(crop_px)))
    return r, key


def hand_sprite_bank(out_npz, crop_px: int, seed: int, renderer=None) -> dict:
    """Render the :class:`HandSprites` bank of the fine-tuning hands (:func:`hold_batch`) at the
    pairs' crop size, from ``default_rng([seed, 2**31])``, and save it to ``out_npz``; ``renderer``
    defaults to this process's without multisampling, as the synthesis workers render."""
    from .render import get_renderer

    renderer = renderer if renderer is not None else get_renderer(msaa=False)
    bank = HandSprites(renderer, np.random.default_rng([seed, 2**31]), S=int(crop_px))
    bank.save(out_npz)
    return {"sprites": int(len(bank.mask)), "lights": int(bank.rgb.shape[1]), "size_px": bank.size_px}


def hold_batch(rng, batch: dict, hands: HandSprites, probability: float, palm_m) -> int:
    """A holding hand on image B of each pair of a training batch (``rgb_b``, ``depth_b``), in
    place, with ``probability``: :meth:`HandSprites.paste` with the palm :math:`U(palm\\_m)` in
    front of the object's origin (a hand in contact with the object, as in the interaction
    captures, where the synthesis's hands stand 50-500 mm in front). Returns the number of
    pairs given a hand."""
    S = batch["rgb_b"].shape[1]
    if hands.size_px != S:
        raise ValueError(f"hand sprites of {hands.size_px} px for {S} px training pairs")
    count = 0
    for i in range(len(batch["rgb_b"])):
        if rng.random() >= probability:
            continue
        depth = batch["depth_b"][i].astype(np.float32)
        hands.paste(rng, batch["rgb_b"][i], depth, palm_m)
        batch["depth_b"][i] = depth
        count += 1
    return count


def augment_observed(rng, rgb, rel_depth, mask, crop: Intrinsics, aug: dict, backgrounds, hands, kinect_fx: float,
                     cos_incidence=None):
    """The observation augmentations of image B, in place order: background, Kinect holes on the
    object (:func:`kinect_holes`, when ``cos_incidence`` is given), hand, HSV jitter, RGB noise,
    blur, depth noise, Kinect depth resolution. Returns ``(rgb, rel_depth, dropout)`` with
    ``dropout`` 0 (none), 1 (RGB dropped) or 2 (depth dropped), applied at training time."""
    S = rgb.shape[0]
    if backgrounds is not None and rng.random() < aug["background"]:
        b_rgb, b_d, b_valid = backgrounds.sample(rng, S)
        # the supporting surface or clutter right behind the object, or a wall further back
        near = rng.random() < aug.get("near_background", 0.0)
        behind = rng.uniform(0.0, NEAR_HI) if near else rng.uniform(NEAR_HI, FAR_M)
        if near:  # a surface right behind the object spans a shallow range of depth
            b_d = b_d * np.float32(rng.uniform(0.1, 0.5))
        empty = ~mask
        rgb[empty] = b_rgb[empty]
        rel_depth[empty] = np.where(b_valid, np.clip(b_d + behind, -FAR_M, FAR_M), FAR_M)[empty]
    if cos_incidence is not None and aug.get("holes", 0.0) > 0:
        rel_depth = kinect_holes(rng, rel_depth, mask, cos_incidence, aug["holes"] * rng.uniform(0.5, 1.5))
    if hands is not None and rng.random() < aug["hand"]:
        hands.paste(rng, rgb, rel_depth)
    if rng.random() < aug["hsv"]:
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV).astype(np.float32)
        hsv[..., 0] = (hsv[..., 0] + rng.uniform(-3, 3)) % 180
        hsv[..., 1:] *= rng.uniform(0.8, 1.2, 2)
        rgb = cv2.cvtColor(np.clip(hsv, 0, 255).astype(np.uint8), cv2.COLOR_HSV2RGB)
    sigma = rng.uniform(0, aug["rgb_noise"])
    if sigma > 0:
        rgb = np.clip(rgb + rng.normal(0, sigma, rgb.shape), 0, 255).astype(np.uint8)
    if rng.random() < aug["blur"]:
        rgb = cv2.GaussianBlur(rgb, (0, 0), rng.uniform(0.3, 1.0))
    valid = rel_depth < FAR_M
    sd = float(mm_to_m(rng.uniform(0, aug["depth_noise_mm"])))
    if sd > 0:
        rel_depth = np.where(valid, np.clip(rel_depth + rng.normal(0, sd, rel_depth.shape), -FAR_M, FAR_M), FAR_M).astype(np.float32)
    if rng.random() < aug["kinect_depth"]:
        rel_depth = kinect_depth_resolution(rel_depth, crop, kinect_fx)
    dropout = 0
    if rng.random() < aug["dropout"]:
        dropout = int(rng.integers(1, 3))
    return rgb, rel_depth, dropout


def rendered_image(albedo, depth_m, crops, z_centre_m, srgb: bool):
    """Image A of a pair, as the network sees it (training pairs, the deep tracker, its closed
    loop): the render's albedo shaded with :data:`DEFAULT_LIGHT` and its depth relative to
    ``z_centre_m`` (:func:`relative_depth`). One tile or a batch (``crops`` one per tile, depth
    ``(N, S, S)``, ``z_centre_m`` broadcasting against it). Returns ``(rgb uint8, depth float32 m)``."""
    return shade(albedo, depth_m, crops, **DEFAULT_LIGHT, srgb=srgb), relative_depth(depth_m, z_centre_m)


# ------------------------------------------------------------------------------- pairs
def make_pairs(renderer, key: str, width_m: float, spec: PairSpec, rng, n: int, backgrounds=None, hands=None,
               camera: Intrinsics = SYNTH_CAMERA) -> dict:
    """``n`` training pairs of one object (mesh ``key`` uploaded to ``renderer``), rendered as two
    tile atlases (poses A and B). Returns the arrays of one chunk (see :func:`synthesize`)."""
    from .kinect import DEPTH

    T_a = sphere_poses(rng, n, spec.radius_m)
    dt, rv = sample_pose_changes(rng, n, spec.dt_m, spec.dr_rad, spec.sampler)
    T_b = apply_pose_change(T_a, dt, rv)
    crops = crop_windows(T_a, width_m, spec.margin, camera, spec.crop_px)
    alb_a, dep_a, _ = renderer.render_tiles(key, T_a, crops)
    alb_b, dep_b, msk_b = renderer.render_tiles(key, T_b, crops)
    S = spec.crop_px
    out = {"rgb_a": np.zeros((n, S, S, 3), np.uint8), "depth_a": np.zeros((n, S, S), np.float16),
           "rgb_b": np.zeros((n, S, S, 3), np.uint8), "depth_b": np.zeros((n, S, S), np.float16),
           "label": encode_labels(dt, rv, spec.dt_m, spec.dr_rad), "delta": np.concatenate([dt, rv], 1).astype(np.float32),
           "dropout": np.zeros(n, np.uint8), "T_a": T_a.astype(np.float32), "mask_b": msk_b > 0}
    z_c = T_a[:, 2, 3]
    srgb = renderer.albedo_is_srgb(key)
    out["rgb_a"], depth_a = rendered_image(alb_a, dep_a, crops, z_c[:, None, None], srgb)
    out["depth_a"] = depth_a.astype(np.float16)
    surf_b = surface_pixels(dep_b, crops)
    rgb_b = shade(alb_b, dep_b, crops, **random_lights(rng, n), srgb=srgb, surface=surf_b)
    rel_b = relative_depth(dep_b, z_c[:, None, None])
    cos_b = cos_incidence(dep_b, crops, surface=surf_b)   # on the object: kinect_holes reads no other pixel
    for i in range(n):
        rgb, d_b, drop = augment_observed(rng, rgb_b[i], rel_b[i], msk_b[i], crops[i], spec.augment, backgrounds, hands,
                                          DEPTH.fx, cos_b[i])  # the depth sensor's angular resolution
        out["rgb_b"][i], out["depth_b"][i], out["dropout"][i] = rgb, d_b, drop
    return out


def make_pairs_naive(renderer, key: str, width_m: float, spec: PairSpec, rng, n: int, backgrounds=None, hands=None,
                     camera: Intrinsics = SYNTH_CAMERA) -> dict:
    """The naive generator, for the benchmark: the same pairs drawn the same way, but each image
    is one full-frame lit render (:meth:`sixdof.render.Renderer.render`) cropped afterwards."""
    from .camera import crop_image
    from .kinect import DEPTH

    T_a = sphere_poses(rng, n, spec.radius_m)
    dt, rv = sample_pose_changes(rng, n, spec.dt_m, spec.dr_rad, spec.sampler)
    T_b = apply_pose_change(T_a, dt, rv)
    S = spec.crop_px
    out = {"rgb_a": [], "depth_a": [], "rgb_b": [], "depth_b": [], "dropout": []}
    for i in range(n):
        win = object_crop_window(T_a[i, :3, 3], width_m, spec.margin, camera)
        crop = camera.cropped(*win, S)
        z_c = T_a[i, 2, 3]
        ra = renderer.render([(key, T_a[i])], camera, light=Light(**DEFAULT_LIGHT))
        lb = random_light(rng)
        rb = renderer.render([(key, T_b[i])], camera, light=Light(**lb))
        d_b = crop_image(rb.depth, win, S)
        rgb_b, d_b, drop = augment_observed(rng, crop_image(rb.rgb, win, S), relative_depth(d_b, z_c), d_b > 0, crop,
                                            spec.augment, backgrounds, hands, DEPTH.fx, cos_incidence(d_b, crop))
        out["rgb_a"].append(crop_image(ra.rgb, win, S))
        out["depth_a"].append(relative_depth(crop_image(ra.depth, win, S), z_c))
        out["rgb_b"].append(rgb_b)
        out["depth_b"].append(d_b)
        out["dropout"].append(drop)
    return {k: np.stack(v) for k, v in out.items()}


def channel_sums(chunk: dict) -> np.ndarray:
    """``(8, 3)`` float64: per channel (:data:`CHANNELS`) the count, sum and sum of squares over
    every pixel of a chunk (RGB in 8-bit levels, depth in relative metres)."""
    rows = []
    for s in ("a", "b"):
        rgb = chunk[f"rgb_{s}"].astype(np.float64)
        for c in range(3):
            x = rgb[..., c]
            rows.append((x.size, x.sum(), np.square(x).sum()))
        d = chunk[f"depth_{s}"].astype(np.float64)
        rows.append((d.size, d.sum(), np.square(d).sum()))
    return np.array(rows, np.float64)


def stats_from_sums(sums) -> tuple[np.ndarray, np.ndarray]:
    """Mean and (population) std per channel from :func:`channel_sums` totals:
    :math:`\\mu = S_1 / N`, :math:`\\sigma = \\sqrt{S_2 / N - \\mu^2}`."""
    s = np.asarray(sums, np.float64)
    mean = s[:, 1] / s[:, 0]
    std = np.sqrt(np.maximum(s[:, 2] / s[:, 0] - mean ** 2, 1e-12))
    return mean, std


# ------------------------------------------------------------------------------ datasets
_ARRAYS = {"rgb_a": (np.uint8, "SS3"), "depth_a": (np.float16, "SS"), "rgb_b": (np.uint8, "SS3"),
           "depth_b": (np.float16, "SS"), "label": (np.float32, (6,)), "delta": (np.float32, (6,)),
           "dropout": (np.uint8, ()), "T_a": (np.float32, (4, 4)), "mask_b": (np.bool_, "SS")}


def _shape(code, S):
    return {"SS3": (S, S, 3), "SS": (S, S)}.get(code, code) if isinstance(code, str) else tuple(code)


_WORKER: dict = {}


def _worker_init(object_id, mesh_path, width_m, spec_dict, backgrounds_path, seed, full_mesh=False):
    from .meshes import crop_mesh, load_mesh
    from .render import get_renderer

    # small crops: rasterised in the calling thread (llvmpipe's threads gain nothing at 48 px
    # alone, and lose where two workers or jobs share 2 cores; the pixels are the same)
    r = get_renderer(msaa=False, raster_threads=0)
    spec = PairSpec(**spec_dict)
    mesh = load_mesh(mesh_path)
    r.add_mesh(f"synth_{object_id}", mesh if full_mesh else crop_mesh(mesh, spec.crop_px))
    _WORKER.update(renderer=r, key=f"synth_{object_id}", width_m=width_m, spec=spec,
                   backgrounds=Backgrounds.load(backgrounds_path) if backgrounds_path else None,
                   hands=HandSprites(r, np.random.default_rng([seed, 2**31]), S=spec.crop_px) if spec.augment["hand"] > 0 else None,
                   seed=seed)


def _worker_shard(args):
    """Fill one shard: its chunks in order, chunk k drawing from ``default_rng([seed, k])``, then
    one write of the whole shard (a shard file has one writer)."""
    import zarr

    store, first_chunk, n_chunks, n_pairs = args
    w = _WORKER
    g = zarr.open_group(store, mode="r+")
    P = g["label"].chunks[0]
    parts, sums = [], {}
    for k in range(first_chunk, first_chunk + n_chunks):
        n = min(P, n_pairs - k * P)
        rng = np.random.default_rng([w["seed"], k])   # the chunk's own stream: any worker count, same data
        parts.append(make_pairs(w["renderer"], w["key"], w["width_m"], w["spec"], rng, n, w["backgrounds"], w["hands"]))
        sums[k] = channel_sums(parts[-1])
    lo = first_chunk * P
    with zarr.config.set({"array.write_empty_chunks": True}):  # every shard on disk, all-zero ones too
        for name in parts[0]:
            block = np.concatenate([p[name] for p in parts])
            g[name][lo:lo + len(block)] = block
    return sums


def synthesize(out_zarr, object_id: str, mesh_path, width_m: float, n_pairs: int, spec: PairSpec, seed: int,
               backgrounds_path=None, processes: int = 1, chunk_pairs: int = 64, shard_chunks: int = 4,
               progress=None, full_mesh: bool = False) -> dict:
    """Write ``n_pairs`` pairs of one object to a new zarr store (atomically: a temporary folder
    renamed at the end). Chunks of ``chunk_pairs`` pairs (one tile atlas each) are grouped
    ``shard_chunks`` to a shard file (zarr v3 sharding); ``processes`` workers (spawned, one
    renderer each) fill whole shards; chunk k draws from ``default_rng([seed, k])``, so the data
    do not depend on the number of processes. Callers' main modules must be import-safe (spawn re-imports them:
    guard scripts with ``if __name__ == "__main__"``). Renders draw the object's crop mesh
    (:func:`sixdof.meshes.crop_mesh`); ``full_mesh`` draws the full mesh instead (the benchmark's
    baseline). Returns the store's attributes."""
    import zarr

    if n_pairs < 1:
        raise ValueError(f"{out_zarr}: n_pairs must be >= 1, got {n_pairs}")
    S = spec.crop_px
    n_chunks = -(-n_pairs // chunk_pairs)
    with atomic.atomic_path(out_zarr) as tmp:
        g = zarr.open_group(str(tmp), mode="w")
        comp = zarr.codecs.BloscCodec(cname="zstd", clevel=3, shuffle="bitshuffle")
        for name, (dt, code) in _ARRAYS.items():
            shp = _shape(code, S)
            g.create_array(name, shape=(n_pairs,) + shp, chunks=(chunk_pairs,) + shp, shards=(chunk_pairs * shard_chunks,) + shp,
                           dtype=dt, compressors=comp, fill_value=0, config={"write_empty_chunks": True})
        jobs = [(str(tmp), k, min(shard_chunks, n_chunks - k), n_pairs) for k in range(0, n_chunks, shard_chunks)]
        init = (object_id, str(mesh_path), float(width_m), spec.to_dict(), str(backgrounds_path) if backgrounds_path else None, seed,
                full_mesh)
        sums = {}
        # each worker holds its own renderer, set up for small crops; they inherit the OpenGL
        # platform chosen here (one probe, not one per worker). One worker runs in this process
        # when it has drawn nothing yet (a synthesis job: no second start-up), else in a child
        select_platform()
        if processes <= 1 and current_renderer() is None:
            _worker_init(*init)
            pool, results = None, map(_worker_shard, jobs)
        else:
            pool = mp.get_context("spawn").Pool(max(1, processes), initializer=_worker_init, initargs=init)
            results = pool.imap_unordered(_worker_shard, jobs)
        try:
            for done, shard_sums in enumerate(results, 1):
                sums.update(shard_sums)
                if progress:
                    progress(done, len(jobs))
        finally:
            if pool is not None:
                pool.close()
                pool.join()
        sums = np.sum([sums[k] for k in sorted(sums)], axis=0)  # a fixed order: the same bits every run
        mean, std = stats_from_sums(sums)
        attrs = {"format": FORMAT, "format_version": FORMAT_VERSION, "object": object_id, "width_m": float(width_m),
                 "n_pairs": int(n_pairs), "seed": int(seed), "spec": spec.to_dict(), "channels": list(CHANNELS),
                 "far_m": FAR_M, "camera": SYNTH_CAMERA.to_dict(), "channel_sums": sums.tolist(),
                 "mean": mean.tolist(), "std": std.tolist()}
        g.attrs.update(attrs)
    return attrs


def open_pairs(path):
    """Open a pair store for reading, checking its format, arrays and sizes; raises ``ValueError``
    naming the store and the problem."""
    import zarr

    path = Path(path)
    try:
        g = zarr.open_group(str(path), mode="r")
        attrs = dict(g.attrs)
    except Exception as exc:  # zarr raises several types for a missing or broken store
        raise ValueError(f"{path}: not a readable zarr pair store ({type(exc).__name__}: {exc})") from None
    if attrs.get("format") != FORMAT:
        raise ValueError(f"{path}: format {attrs.get('format')!r}, expected {FORMAT!r}")
    n, S = attrs["n_pairs"], attrs["spec"]["crop_px"]
    for name, (dt, code) in _ARRAYS.items():
        if name not in g:
            raise ValueError(f"{path}: array {name!r} is missing")
        a = g[name]
        if a.shape != (n,) + _shape(code, S) or a.dtype != np.dtype(dt):
            raise ValueError(f"{path}: array {name!r} is {a.dtype}{a.shape}, expected {np.dtype(dt)}{(n,) + _shape(code, S)}")
        have, want = chunk_file_counts(path / name, a)
        if have != want:
            raise ValueError(f"{path}: array {name!r} is truncated: {have} of {want} shard files present under "
                             f"{path / name / 'c'}")
    return g


# ------------------------------------------------------------------------------ backgrounds
def extract_backgrounds(raw_session_dir, out_npz, max_frames: int = 64, size=(320, 180)) -> dict:
    """Aligned RGB-D backgrounds from a recording of the empty rig: each colour frame with the
    depth registered to it (factory calibration), both resized to ``size``; written atomically."""
    from .camera import PinholeToDistorted, depth_mm_to_m, register_depth
    from .kinect import open_recording

    rec = open_recording(raw_session_dir)
    calib = rec.calibration
    n = rec.n_frames("color")
    if n == 0:
        raise ValueError(f"{raw_session_dir}: no colour frames to use as backgrounds")
    idx = np.unique(np.linspace(0, n - 1, min(n, max_frames)).round().astype(int))
    rays = PinholeToDistorted(calib.depth).rays[..., :2]
    rgbs, depths = [], []
    for i in idx:
        z = register_depth(depth_mm_to_m(rec.depth_mm(int(min(i, rec.n_frames("depth") - 1)))), calib.depth, calib.color,
                           calib.T_depth_to_color, rays=rays)
        rgbs.append(cv2.resize(rec.color(int(i)), size, interpolation=cv2.INTER_AREA))
        depths.append(cv2.resize(z, size, interpolation=cv2.INTER_NEAREST))
    with atomic.atomic_path(out_npz) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, rgb=np.stack(rgbs), depth_m=np.stack(depths))
    return {"frames": len(idx), "size": list(size)}


def backgrounds_from_folder(folder, out_npz, size=(320, 180)) -> dict:
    """Backgrounds from any folder of RGB-D frames: ``<name>.png`` colour with ``<name>d.png``
    16-bit depth in mm beside it (the release layout), already aligned."""
    from .camera import depth_mm_to_m

    folder = Path(folder)
    pairs = sorted(p for p in folder.glob("*.png") if not p.stem.endswith("d") and (folder / f"{p.stem}d.png").is_file())
    if not pairs:
        raise ValueError(f"{folder}: no <name>.png / <name>d.png RGB-D pairs found")
    rgbs, depths = [], []
    for p in pairs:
        rgb = cv2.imread(str(p), cv2.IMREAD_COLOR)
        d = cv2.imread(str(folder / f"{p.stem}d.png"), cv2.IMREAD_UNCHANGED)
        if rgb is None or d is None or d.dtype != np.uint16:
            raise ValueError(f"{p}: unreadable colour, or its depth is not 16-bit")
        rgbs.append(cv2.resize(rgb[..., ::-1], size, interpolation=cv2.INTER_AREA))
        depths.append(cv2.resize(depth_mm_to_m(d), size, interpolation=cv2.INTER_NEAREST))
    with atomic.atomic_path(out_npz) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, rgb=np.stack(rgbs), depth_m=np.stack(depths))
    return {"frames": len(pairs), "size": list(size)}
