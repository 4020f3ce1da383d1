"""A simulator of the Vicon + Kinect V2 capture rig of Garon et al. (2018).

It writes exactly the raw formats of a real rig (:mod:`sixdof.vicon`, :mod:`sixdof.kinect`;
docs/raw_formats.md) into ``raw/<session>/`` and keeps what only a simulator knows (the time
offset, the calibrations, the true poses, the depth bias, marker-free depth) apart in
``truth/<session>/``. Only accuracy reports may read the truth.

Physical time ``t`` (s) is hidden. The Vicon clock reads ``t + a`` and counts frames
``f = round((t + a) * rate)``; the Kinect clock reads ``t + b`` in 0.125 ms ticks. The unknown
constant offset is ``delta = a - b``: ``t_vicon = t_kinect + delta``.

Sessions (names are the folder names):

- ``calib_pivot_<k>``: the probe's tip held on checkerboard corner k and pivoted (Vicon only);
- ``calib_checkerboard``: the board moved at varying speed in front of the Kinect;
- ``calib_depth_target``: a planar target held at several distances;
- ``calib_background``: the empty rig from several viewpoints (backgrounds for training pairs);
- ``<object>-objcal``: the object static on the table in three placements;
- ``<object>-<sequence>``: the paper's 27 sequences (:mod:`sixdof.scenarios`).
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from . import atomic, kinect, scene, vicon
from .camera import PinholeToDistorted, depth_m_to_mm, project
from .geometry import (
    compose,
    fit_rigid,
    inverse,
    look_at,
    m_to_mm,
    make_pose,
    mm_to_m,
    ms_to_s,
    pose_from_rotvec,
    transform_points,
)
from .hashing import derive_seed
from .images import colourise_depth, write_png
from .kinect import COLOR_FULL, DEPTH  # the Kinect V2's nominal intrinsics
from .plan import parse_session

SENSOR_DEFAULTS = {
    "vicon_noise_static_mm": 0.15,      # marker noise of a static body
    "vicon_noise_per_mps_mm": 0.9,      # extra marker noise per m/s of marker speed (<= 2 mm)
    "vicon_dropout_start": 0.004,       # per marker and 10 ms (a frame at 100 Hz)
    "vicon_dropout_end": 0.15,
    "vicon_missing_frame": 0.003,       # whole frames lost
    "vicon_min_cameras": 3,             # cameras that must see a marker to reconstruct it (Nexus default)
    "depth_noise_mm": 0.6,              # sigma = a + b z^2
    "depth_noise_per_m2_mm": 1.2,
    "flying_pixel_prob": 0.35,
    "grazing_start_deg": 72.0,
    "depth_min_m": 0.5,
    "depth_max_m": 4.5,
    "marker_patch_mm": 18.0,            # side of the retro-reflective artefact patch
    "marker_spike_prob": 0.4,           # share of patch pixels with a large spike
    "marker_spike_sigma_mm": 250.0,
    "marker_hole_prob": 0.25,           # share of patch pixels lost
    "color_noise": 2.0,                 # sigma, 8-bit levels
    "color_exposure_ms": 10.0,          # colour exposure (motion blur); the Kinect V2 sets it itself,
                                        # up to 33 ms at 30 fps (longer in low light, at 15 fps)
    "depth_integration_ms": 12.0,       # span of the phase images of one depth frame (assumed)
    "motion_edge_step_m": 0.03,         # depth change during it that marks a moving edge
    "motion_edge_invalid": 0.6,         # share of moving-edge pixels the sensor drops
    "timestamp_jitter_ms": 0.3,
    "capture_jitter_ms": 0.5,
}

BOARD = {"cols": 9, "rows": 6, "square_m": 0.03, "margin_m": 0.03}
PROBE_LENGTH_M = 0.15          # tip to marker centre
PROBE_MARKER_DIAMETER_M = 0.01



# ---------------------------------------------------------------------------------------- rig
@dataclass
class Rig:
    """The constants of one (simulated) rig, all drawn from the seed."""

    calib: kinect.FactoryCalibration
    T_knt_to_kntm: np.ndarray
    kinect_markers: np.ndarray          # (5, 3) in kntm
    T_pattern_to_brd: np.ndarray
    board_markers: np.ndarray           # (5, 3) in brd
    target_markers: np.ndarray          # (4, 3) in tgt (= target face frame)
    delta_s: float                      # t_vicon = t_kinect + delta
    kinect_clock_s: float               # b
    depth_scale: float                  # measured z = scale * z + offset
    depth_offset_m: float
    depth_delay_s: float                # depth captured this long after colour
    sensor: dict = field(default_factory=dict)

    @property
    def vicon_clock_s(self) -> float:
        return self.kinect_clock_s + self.delta_s

    def corners_pattern(self) -> np.ndarray:
        """Inner corners in the pattern frame, OpenCV row-major order, (M, 3)."""
        c, r, s = BOARD["cols"] - 1, BOARD["rows"] - 1, BOARD["square_m"]
        jj, ii = np.mgrid[0:r, 0:c]
        return np.column_stack([ii.ravel() * s, jj.ravel() * s, np.zeros(ii.size)])

    def pivot_corners(self) -> list[int]:
        """Indices (row-major) of the four outer inner corners that are pivot-calibrated."""
        c, r = BOARD["cols"] - 1, BOARD["rows"] - 1
        return [0, c - 1, (r - 1) * c, r * c - 1]


def make_rig(seed: int, color_size=(960, 540), sensor: dict | None = None) -> Rig:
    rng = np.random.default_rng(derive_seed(seed, "rig"))
    color = COLOR_FULL.resized(*color_size)
    T_d2c = pose_from_rotvec(np.deg2rad(rng.normal(0, 0.3, 3)), [0.0521 + rng.normal(0, 0.001), rng.normal(0, 0.001), rng.normal(0, 0.001)])
    calib = kinect.FactoryCalibration(color, DEPTH, T_d2c)
    # Kinect markers on the housing top; the RGB camera sits ~7 cm below and in front of them
    km = np.column_stack([rng.uniform(-0.11, 0.11, 5), rng.uniform(-0.03, 0.03, 5), rng.uniform(-0.02, 0.02, 5)])
    km -= km.mean(axis=0)
    T_knt_to_kntm = make_pose(Rotation.from_euler("xyz", rng.normal(0, 4, 3), degrees=True).as_matrix()
                              @ Rotation.from_euler("x", -90, degrees=True).as_matrix(),
                              [rng.normal(0.02, 0.01), rng.normal(-0.03, 0.01), rng.normal(-0.07, 0.01)])
    # board markers in the margin, raised 6 mm in front of the printed face
    w = (BOARD["cols"] - 2) * BOARD["square_m"]
    h = (BOARD["rows"] - 2) * BOARD["square_m"]
    mpat = np.array([[-0.045, -0.045, -0.006], [w + 0.045, -0.045, -0.006], [w + 0.045, h + 0.045, -0.006],
                     [-0.045, h + 0.045, -0.006], [w * rng.uniform(0.2, 0.8), -0.047, -0.006]])
    R_b = Rotation.random(rng=rng).as_matrix()
    c_b = mpat.mean(axis=0)
    T_pattern_to_brd = make_pose(R_b, -R_b @ c_b)
    board_markers = transform_points(T_pattern_to_brd, mpat)
    target_markers = np.array([[-0.3, -0.3, -0.006], [0.3, -0.3, -0.006], [0.3, 0.3, -0.006], [-0.25, 0.32, -0.006]])
    return Rig(calib, T_knt_to_kntm, km, T_pattern_to_brd, board_markers, target_markers,
               delta_s=float(rng.uniform(-0.08, 0.08)), kinect_clock_s=float(rng.uniform(50, 500)),
               depth_scale=float(rng.uniform(1.006, 1.014)), depth_offset_m=float(rng.uniform(-0.012, -0.004)),
               depth_delay_s=float(rng.uniform(0.003, 0.012)), sensor={**SENSOR_DEFAULTS, **(sensor or {})})


@dataclass
class ObjectBody:
    """An object with its marker body: markers in ``obj`` and the Vicon subject frame ``objm``."""

    id: str
    mesh: object
    markers_obj: np.ndarray
    T_obj_to_objm: np.ndarray
    normals_obj: np.ndarray | None = None   # outward surface normal under each marker (obj)

    @property
    def markers_objm(self) -> np.ndarray:
        return transform_points(self.T_obj_to_objm, self.markers_obj)


def make_object_body(object_id: str, mesh, seed: int, n_markers: int = 7, marker_diameter_m: float = 0.003) -> ObjectBody:
    rng = np.random.default_rng(derive_seed(seed, "markers", object_id))
    centres, _, normals = scene.marker_layout(mesh, n_markers, rng, marker_diameter_m / 2)
    R = Rotation.random(rng=rng).as_matrix()  # the subject's axes: the world's when it was created
    c = centres.mean(axis=0)
    return ObjectBody(object_id, mesh, centres, make_pose(R, -R @ c), normals)


# ----------------------------------------------------------------------------------- motions
# Hand motion of the interaction sequences. Each kind oscillates about a rest pose with smooth
# sinusoids (continuous acceleration); peak speeds are set, the amplitudes follow from them:
# ``v_mps`` peak translation speed of the object's centre (m/s), ``w_dps`` peak angular speed
# (deg/s), ``f_hz`` the main frequency. At 30 fps, 1.5 m/s is 50 mm/frame and 600 deg/s
# 20 deg/frame. Human references: hand translation in fast reaching and shaking reaches
# 1.5-2 m/s with 1-3 g; wrist pronation-supination peaks near 1000 deg/s. ``curl`` closes the
# grip (the fingers cross the side facing the camera), ``reach_m`` lengthens the fingers, ``hands``
# 2 adds the other hand on the far side (free-hard: shaken with both hands).
INTERACTION_MOTIONS = {
    "translation": {"v_mps": 1.55, "w_dps": 60.0, "f_hz": 1.8, "curl": 0.8, "reach_m": 0.0},
    "rotation": {"v_mps": 0.12, "w_dps": 680.0, "f_hz": 1.6, "curl": 0.8, "reach_m": 0.0},
    "full": {"v_mps": 1.1, "w_dps": 450.0, "f_hz": 1.4, "curl": 0.8, "reach_m": 0.0},
    "hard": {"v_mps": 1.75, "w_dps": 900.0, "f_hz": 2.2, "curl": 1.0, "reach_m": 0.03, "hands": 2},
}


ROT_RATIOS = (1.0, 1.23, 0.81)


def _oscillation(t, axes, omega, phases, ratios=(1.0, 1.37, 0.71)):
    """(N, 3): ``sum_k axes[k] * (sin(ratios[k] omega t + phases[k]) - sin(phases[k]))``, zero at
    t = 0; ``axes`` (3, 3) holds one amplitude vector per term."""
    t = np.asarray(t, dtype=np.float64)[:, None]
    out = np.zeros((t.shape[0], 3))
    for a, r, ph in zip(axes, ratios, phases):
        out += np.asarray(a)[None] * (np.sin(r * omega * t + ph) - np.sin(ph))
    return out


def _peak_rate(f, duration_s: float, n: int = 4000, angular: bool = False) -> float:
    """Largest speed of ``f(t)`` (translations (N, 3) in m, or rotation vectors in rad) over
    [0, duration], from finite differences on ``n`` samples (m/s or rad/s)."""
    t = np.linspace(0.0, duration_s, n)
    x = f(t)
    dt = t[1] - t[0]
    if angular:
        R = Rotation.from_rotvec(x)
        return float(np.max((R[1:] * R[:-1].inv()).magnitude()) / dt)
    return float(np.max(np.linalg.norm(np.diff(x, axis=0), axis=1)) / dt)


def _other_key(object_id: str) -> str:
    """The renderer's key of an "other" mesh (clutter, distractors)."""
    return f"other_{object_id}"


def _dist_to_segment(p, a, b) -> float:
    """Distance from point ``p`` to the segment [a, b] (any dimension)."""
    p, a, b = (np.asarray(x, dtype=np.float64) for x in (p, a, b))
    ab = b - a
    u = 0.0 if not ab.any() else float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.linalg.norm(p - a - u * ab))


def _resting_pose(mesh, rng, xy, z_base):
    """A stable-looking random placement: random yaw, one of the mesh's principal axes up."""
    R = Rotation.from_euler("zx", [rng.uniform(0, 360), rng.choice([0, 90, 180, 270])], degrees=True).as_matrix()
    low = (mesh.vertices @ R.T)[:, 2].min()
    return make_pose(R, [xy[0], xy[1], z_base - low])


def _plan_gap(points_a, points_b) -> float:
    """The smallest distance (m) between two point sets (N, 2) and (M, 2) in plan."""
    return float(np.linalg.norm(np.asarray(points_a)[:, None] - np.asarray(points_b)[None], axis=2).min())


def sight_fraction(target_m, eye_m, top_z_m: float, largest: float) -> float | None:
    r"""Where along the line of sight from ``target_m`` (the fraction 0) to the camera at
    ``eye_m`` (1) an occluder standing on the table, its top at height ``top_z_m`` (world z, m),
    still reaches the line: the largest :math:`f \le` ``largest`` with
    :math:`z_t + f (z_e - z_t) \le` ``top_z_m``; None where the occluder is lower than the target
    point itself. (A camera looking down sees over a short occluder unless it stands close.)"""
    zt, ze = float(target_m[2]), float(eye_m[2])
    if top_z_m < zt:
        return None
    if ze <= zt:
        return float(largest)
    return float(min(largest, (top_z_m - zt) / (ze - zt)))


def turntable_offset(mesh, R_rest, rng, range_m, radius_m: float = scene.TURNTABLE_RADIUS_M,
                     rim_m: float = 0.01) -> np.ndarray:
    r"""Where a hand puts an object "in the middle" of the turntable: the (x, y) offset (m) of the
    object's origin from the turntable's axis, in the turntable's frame. Its direction is uniform
    and its length :math:`r` uniform in ``range_m`` ``(lo, hi)``, then shortened where needed so
    that the object, rotated by ``R_rest``, rests on the turntable: its centre of mass (the
    surface centroid :math:`c`, ``mesh.centroid``) at least ``rim_m`` inside the rim,
    :math:`\|c_{xy} + o\| \le` ``radius_m`` - ``rim_m``. The rest of the object may overhang the
    rim, as a long object on a small turntable does. An object off the axis moves on a circle as
    the turntable turns, by :math:`2 r \sin(\omega t / 2)` after :math:`t` seconds at
    :math:`\omega` rad/s, which a tracker that does not move cannot follow."""
    lo, hi = (float(x) for x in range_m)
    if not 0.0 <= lo <= hi:
        raise ValueError(f"simulate.turntable_offset_mm: need 0 <= low <= high, got {range_m} (m)")
    a = rng.uniform(0.0, 2.0 * np.pi)
    u = np.array([np.cos(a), np.sin(a)])
    c = (np.asarray(R_rest, np.float64) @ np.asarray(mesh.centroid, np.float64))[:2]
    r = rng.uniform(lo, hi)
    while r > 0 and np.linalg.norm(c + r * u) > radius_m - rim_m:
        r *= 0.9 if r > 1e-4 else 0.0
    return r * u


def occluder_edge(points_cam_m, percent: float, orientation: str) -> float:
    r"""Where the occlusion scenario's panel puts its edge so that it hides ``percent`` % of the
    object's extent across that edge: the edge's normalised image coordinate :math:`e` (its camera
    coordinate over depth, at every depth of the panel's plane), from the object's surface points
    ``points_cam_m`` (N, 3) in the colour camera frame (m; z forward, x right, y down), those of
    every pose of the recording stacked. With the points' extent :math:`[a, b]` in :math:`x/z`
    (``orientation`` ``"h"``: the panel enters from the left, hiding :math:`x/z < e`) or in
    :math:`y/z` (``"v"``: it rises from the bottom, hiding :math:`y/z > e`),

    .. math:: e_h = a + p\,(b - a), \qquad e_v = b - p\,(b - a), \qquad p = \text{percent} / 100.

    The paper computes the amount of occlusion on the object's largest dimension; here the
    dimension is the one the panel's edge sweeps across, as seen from the camera, so that a long
    object turned end-on is not hidden entirely at 75 % (the object's extent over the whole
    recording: a turning object's varies from frame to frame behind a static panel)."""
    pts = np.asarray(points_cam_m, dtype=np.float64)
    if orientation not in ("h", "v"):
        raise ValueError(f"occluder orientation {orientation!r}: need 'h' or 'v'")
    if not 0.0 <= percent <= 100.0:
        raise ValueError(f"occlusion percent {percent}: need 0..100")
    if len(pts) == 0 or np.any(pts[:, 2] <= 0):
        raise ValueError("occluder_edge: need points in front of the camera (z > 0)")
    u = pts[:, 0 if orientation == "h" else 1] / pts[:, 2]
    a, b, q = float(u.min()), float(u.max()), float(percent) / 100.0
    return a + q * (b - a) if orientation == "h" else b - q * (b - a)


class SessionMotion:
    """Poses of every body of a session as functions of physical time (relative to its start).

    ``poses(t)`` returns ``{body: (N, 4, 4) T_body_to_vcn}``; bodies: ``knt`` (colour camera),
    ``obj``, ``hand``, ``turntable``, ``panel``, ``distractor_<k>``, ``pattern`` (board),
    ``target``, and ``probe_tip`` / ``probe_marker`` (positions, translation only).
    """

    def __init__(self, spec: dict, rig: Rig, body: ObjectBody | None, rng: np.random.Generator, durations: dict,
                 others: dict | None = None, n_clutter: int = 0):
        self.spec, self.rig, self.body, self.rng = spec, rig, body, rng
        kind = spec["kind"]
        self.windows = [(0.0, durations.get(kind if kind != "sequence" else spec["scenario"], 1.0))]
        self.static = {}
        self.mesh_keys = {}      # body -> the renderer's mesh keys drawn at its pose (default: its name)
        # the "other" meshes, in a per-session order: distractors first, then table clutter
        ids = sorted(others or {})
        self.others = {i: others[i] for i in (rng.permutation(ids).tolist() if ids else [])}
        self.n_clutter = n_clutter
        self.hand_mesh = self.hand_capsules = None
        getattr(self, f"_setup_{kind}")(durations)

    def _add_clutter(self, keep_out, skip: int = 0):
        """Up to ``n_clutter`` "other" meshes resting on the table, apart from each other and out
        of ``keep_out``, a list of ``(a (2,), b (2,), radius)`` table-plane segments to keep free
        (the object's place and its line of sight to the camera). Rejection sampling."""
        rng, placed = self.rng, []
        for k, (oid, mesh) in enumerate(list(self.others.items())[skip:skip + self.n_clutter]):
            r_fp = 0.5 * float(np.linalg.norm(mesh.extents[:2]))
            for _ in range(60):
                xy = np.array([rng.uniform(-0.62 + r_fp, 0.62 - r_fp), rng.uniform(-0.38 + r_fp, 0.4 - r_fp)])
                if any(_dist_to_segment(xy, a, b) < rad + r_fp for a, b, rad in keep_out):
                    continue
                if any(np.linalg.norm(xy - q) < r_fp + rq + 0.02 for q, rq in placed):
                    continue
                placed.append((xy, r_fp))
                self.static[f"clutter_{k}"] = _resting_pose(mesh, rng, xy, scene.TABLE_TOP_Z_M)
                self.mesh_keys[f"clutter_{k}"] = [_other_key(oid)]
                break

    # each _setup_ fills self.static (constant bodies), self.windows (recorded time spans) and self._dyn
    def _setup_pivot(self, d):
        rng = self.rng
        self.T_pattern = make_pose(Rotation.from_euler("xz", [180, rng.uniform(-30, 30)], degrees=True).as_matrix(),
                                   [rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.2), scene.TABLE_TOP_Z_M + 0.005])
        corner = self.rig.corners_pattern()[self.rig.pivot_corners()[self.spec["corner"]]]
        self.tip = transform_points(self.T_pattern, corner[None])[0]
        self.static["pattern"] = self.T_pattern
        self.ph = rng.uniform(0, 2 * np.pi, 2)

    def _setup_checkerboard(self, d):
        self.static["knt"] = look_at([0.0, -1.1, 1.25], [0.0, 0.2, 1.0])
        self.ph = self.rng.uniform(0, 2 * np.pi, 6)

    def _setup_depth_target(self, d):
        self.static["knt"] = look_at([0.0, -1.1, 1.1], [0.0, 0.5, 1.0])
        dists = d.get("depth_target_distances_m", [0.6, 1.0, 1.4, 1.8])
        hold = d.get("depth_target", 0.3)
        self.windows = [(k * (hold + 1.0), k * (hold + 1.0) + hold) for k in range(len(dists))]
        K = self.static["knt"]
        self.targets = []
        for dist in dists:
            centre = transform_points(K, [[self.rng.uniform(-0.1, 0.1), self.rng.uniform(-0.05, 0.05), dist]])[0]
            tilt = Rotation.from_euler("xy", self.rng.uniform(-15, 15, 2), degrees=True).as_matrix()
            self.targets.append(make_pose(K[:3, :3] @ tilt, centre))  # face (-z) towards the camera

    def _setup_background(self, d):
        """The empty rig (no tracked object) seen from several viewpoints, the Kinect moved by
        hand between short static holds: backgrounds for the synthetic training pairs."""
        rng, hold = self.rng, d.get("background", 0.1)
        n_views = int(d.get("background_views", 8))
        self.windows = [(k * (hold + 0.5), k * (hold + 0.5) + hold) for k in range(n_views)]
        self.views = []
        for _ in range(n_views):
            az, el, dist = rng.uniform(-np.pi / 2, np.pi / 2), np.deg2rad(rng.uniform(5, 35)), rng.uniform(0.6, 1.8)
            target = np.array([rng.uniform(-0.4, 0.4), rng.uniform(0.0, 0.8), scene.TABLE_TOP_Z_M + rng.uniform(0.0, 0.4)])
            eye = target + dist * np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
            self.views.append(look_at(eye, target))
        tt = np.array([rng.uniform(-0.3, 0.3), rng.uniform(0.0, 0.2)])
        self.static["turntable"] = make_pose(t_m=[tt[0], tt[1], scene.TABLE_TOP_Z_M + 0.03])
        self._add_clutter([(tt, tt, 0.22)])

    def _setup_objcal(self, d):
        hold = d.get("objcal", 0.5)
        self.windows = [(k * (hold + 1.0), k * (hold + 1.0) + hold) for k in range(3)]
        self.placements = [_resting_pose(self.body.mesh, self.rng, (self.rng.uniform(-0.15, 0.15), self.rng.uniform(0.0, 0.2)),
                                         scene.TABLE_TOP_Z_M) for _ in range(3)]
        c = self.placements[0][:3, 3]
        self.static["knt"] = look_at(c + [0.0, -0.7, 0.45], c)

    def _setup_sequence(self, d):
        rng, p, sc = self.rng, self.spec["params"], self.spec["scenario"]
        mesh = self.body.mesh
        if sc == "stability":
            self.T_obj = _resting_pose(mesh, rng, (0.0, 0.1), scene.TABLE_TOP_Z_M)
            c = self.T_obj[:3, 3]
            az = np.deg2rad([-50, -15, 20, 55][p["viewpoint"] - 1] + rng.uniform(-5, 5))
            el = np.deg2rad(rng.uniform(20, 35))
            eye = c + p["distance_m"] * np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
            self.static["knt"] = look_at(eye, c)
            self.static["obj"] = self.T_obj
            lateral = np.cross(eye - c, [0, 0, 1.0])
            lateral /= np.linalg.norm(lateral)
            if p["distractors"]:
                # in front of the object, overlapping one side each, 0.55 m or more from the camera
                # (the Kinect V2 measures no depth closer than 0.5 m): an "other" object standing
                # on the table and a hand held still, palm down, fingers towards the object. Each
                # hides about a third of the object's width from its side, seen from the camera:
                # its inner edge lies 0.3 r from the line of sight to the object's mid-height point
                # (r: the object's half-width across that line), scaled to the occluder's
                # distance, and it stands where that line of sight passes through it
                # (sight_fraction; before, both stood below the line and hid nothing)
                v_obj = mesh.vertices @ self.T_obj[:3, :3].T
                r_o = float(np.abs(v_obj[:, :2] @ lateral[:2]).max())
                mid = np.array([c[0], c[1], scene.TABLE_TOP_Z_M + float(np.ptp(v_obj[:, 2])) / 2])
                f_far = 1.0 - 0.55 / float(np.linalg.norm(eye - mid))  # the occluders' largest fraction
                plan_obj = (v_obj[:: max(1, len(v_obj) // 400), :2] + c[:2])  # the object's points in plan
                chosen = None
                for oid, om in list(self.others.items()) * 3:  # each "other" in up to 3 random rest poses
                    if chosen is not None:
                        break
                    T_d = _resting_pose(om, rng, (0.0, 0.0), scene.TABLE_TOP_Z_M)
                    v_d = om.vertices @ T_d[:3, :3].T
                    r_d, h_d = float(np.abs(v_d[:, :2] @ lateral[:2]).max()), float(np.ptp(v_d[:, 2]))
                    # a short occluder hides the object's lower part: the line of sight to the
                    # object's mid-height, or to half the occluder's height if that is lower
                    aim = np.array([mid[0], mid[1], min(mid[2], scene.TABLE_TOP_Z_M + 0.5 * h_d)])
                    f_top = sight_fraction(aim, eye, scene.TABLE_TOP_Z_M + 0.75 * h_d, f_far)
                    if f_top is None:
                        continue
                    # the nearest place to the object, from 0.22 of the way on, where the two
                    # stand 1 cm apart or more on the table (their surface points, in plan)
                    plan_d = v_d[:: max(1, len(v_d) // 400), :2]
                    ok = [f for f in np.linspace(min(0.22, f_top), f_top, 9)
                          if _plan_gap(plan_obj, plan_d + (aim + f * (eye - aim) - lateral * (r_d + 0.3 * r_o * (1 - f)))[:2]) >= 0.01]
                    if ok:
                        chosen = (oid, om, T_d, r_d, ok[0], aim)
                if chosen is not None:  # the first "other" that reaches the line of sight there
                    oid, om, T_d, r_d, frac, aim = chosen
                    self.others = {oid: om, **{k: v for k, v in self.others.items() if k != oid}}
                    pos = aim + frac * (eye - aim) - lateral * (r_d + 0.3 * r_o * (1 - frac))
                    T_d[:2, 3] += pos[:2]
                    self.static["distractor_0"] = T_d
                    self.mesh_keys["distractor_0"] = [_other_key(oid)]
                frac, finger_m = min(0.3, f_far), 0.14  # the fingertips lie 0.14 m from the palm's centre
                pos = mid + frac * (eye - mid) + lateral * (finger_m - 0.3 * r_o * (1 - frac))
                yaw = np.arctan2(-lateral[1], -lateral[0])  # fingers (+x) across, the forearm out of view
                R_rest = Rotation.from_euler("ZX", [yaw, np.pi]).as_matrix()  # palm down
                self.static["hand_rest"] = make_pose(R_rest, pos)
            to_cam = (eye - c)[:2]
            self._add_clutter([(c[:2], c[:2] + 1.5 * to_cam, 0.12 + 0.5 * float(mesh.extents.max()))],
                              skip=1 if p["distractors"] else 0)
        elif sc == "occlusion":
            top = np.array([0.0, 0.1, scene.TABLE_TOP_Z_M + 0.03])
            self.static["turntable"] = make_pose(t_m=top)
            self.T_rest = _resting_pose(mesh, rng, (0.0, 0.0), 0.0)
            self.T_rest[:2, 3] = turntable_offset(mesh, self.T_rest[:3, :3], rng,
                                                  mm_to_m(np.asarray(d.get("turntable_offset_mm", (20.0, 40.0)))))
            self.omega = np.deg2rad(d.get("turntable_deg_s", 40.0)) * rng.choice([-1, 1])
            self.yaw0 = rng.uniform(0, 2 * np.pi)
            v_rest = mesh.vertices @ self.T_rest[:3, :3].T
            centre = top + [0, 0, float(np.ptp(v_rest[:, 2]) / 2)]  # mid-height of the object resting on top
            el = np.deg2rad(15)
            eye = centre + p["distance_m"] * np.array([0.0, -np.cos(el), np.sin(el)])
            K = look_at(eye, centre)
            self.static["knt"] = K
            pct = p["occlusion_percent"]
            if pct > 0:
                # the panel covers pct % of the object's extent across its edge, as the camera
                # sees the object over the recording (occluder_edge), 0.3 m in front of it
                z_pan = p["distance_m"] - 0.3
                pw, ph = scene.PANEL_SIZE_M
                t = np.linspace(self.windows[0][0], self.windows[-1][1], 25)
                T_obj_to_cam = compose(np.repeat(inverse(K)[None], len(t), 0), self.poses(t)["obj"])
                pts = mesh.vertices[:: max(1, len(mesh.vertices) // 4000)]
                cam = np.concatenate([transform_points(T, pts) for T in T_obj_to_cam])
                edge = occluder_edge(cam, pct, p["orientation"]) * z_pan
                if p["orientation"] == "h":   # enters from the left of the image
                    local = [edge - pw / 2, 0.0, z_pan]
                else:                          # enters from the bottom of the image (camera +y)
                    local = [0.0, edge + ph / 2, z_pan]
                self.static["panel"] = compose(K, make_pose(np.eye(3), local))
            self._add_clutter([(top[:2], top[:2] + 1.5 * (eye - top)[:2], 0.3)])
        else:  # interaction
            prof = INTERACTION_MOTIONS[p["motion"]]
            c0 = np.array([0.0, 0.15, 1.05])
            K = look_at([0.05, -0.75, 1.2], c0)
            self.static["knt"] = K
            self.R0 = Rotation.random(rng=rng).as_matrix()
            self.c0 = c0
            # translation: mostly across the image, less up-down and in depth (camera axes)
            axes_t = K[:3, :3] @ np.diag([1.0, 0.45, 0.3])
            phases_t, phases_r = rng.uniform(0, 2 * np.pi, 3), rng.uniform(0, 2 * np.pi, 3)
            # rotation: mostly about the forearm (pronation-supination, the wrist's widest range),
            # less about the two other axes of the wrist (flexion, deviation); random signs
            forearm = np.array([0.0, 1.0, -0.15]) / np.hypot(1.0, 0.15)
            flex = np.array([1.0, 0.0, 0.0])
            axes_r = np.array([forearm, 0.6 * flex, 0.4 * np.cross(forearm, flex)]) * rng.choice([-1, 1], (3, 1))
            self.omega = 2 * np.pi * prof["f_hz"]
            dur = d.get("interaction", 1.0) + 1.0
            self.axes_t = axes_t.T / _peak_rate(lambda t: _oscillation(t, axes_t.T, self.omega, phases_t), dur) * prof["v_mps"]
            self.phases_t, self.phases_r = phases_t, phases_r
            scale = np.deg2rad(prof["w_dps"])
            self.axes_r = axes_r
            for _ in range(4):  # the rotation rate is not linear in the amplitude: iterate
                peak = _peak_rate(lambda t: _oscillation(t, self.axes_r, self.omega, phases_r, ROT_RATIOS), dur,
                                  angular=True)
                self.axes_r = self.axes_r * (scale / peak)
            # the hand grips the object from below, fingers curling up the side facing the camera
            T0 = make_pose(self.R0, c0)
            v0 = mesh.vertices @ self.R0.T
            low, front = v0[:, 2].min(), v0[:, 1].min()
            self.hand_mesh = scene.hand(prof["curl"], prof["reach_m"])
            self.hand_capsules = scene.hand_capsules(prof["curl"], prof["reach_m"])
            R_hand = np.column_stack([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]])  # x -> -y (camera), z up
            palm = c0 + [0.0, min(0.0, front + 0.05), low - 0.016]
            self.T_hand_to_obj = inverse(T0) @ make_pose(R_hand, palm)
            if prof.get("hands", 1) == 2:  # the other hand grips the far side: the first one turned half a turn
                half = make_pose(t_m=c0) @ make_pose(Rotation.from_euler("z", 180, degrees=True).as_matrix()) \
                    @ make_pose(t_m=-c0)
                self.T_hand2_to_obj = inverse(T0) @ half @ make_pose(R_hand, palm)
            eye = K[:3, 3]
            self._add_clutter([(c0[:2], c0[:2] + 1.5 * (eye - c0)[:2], 0.25)])

    def poses(self, t) -> dict:
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        n = len(t)
        out = {k: np.repeat(v[None], n, axis=0) for k, v in self.static.items()}
        kind = self.spec["kind"]
        if kind == "pivot":
            theta = np.deg2rad(25 + 12 * np.sin(2 * np.pi * 0.31 * t + self.ph[0]))
            psi = 2 * np.pi * 0.37 * t + self.ph[1]
            up = np.column_stack([np.sin(theta) * np.cos(psi), np.sin(theta) * np.sin(psi), np.cos(theta)])
            out["probe_marker"] = make_pose(t_m=self.tip + PROBE_LENGTH_M * up)
        elif kind == "checkerboard":
            K = self.static["knt"]
            ph = 2 * np.pi * (0.15 * t + 0.03 * t * t)  # a chirp: the board moves faster and faster
            local = np.column_stack([0.22 * np.sin(ph + self.ph[0]), 0.12 * np.sin(1.3 * ph + self.ph[1]),
                                     1.0 + 0.3 * np.sin(0.7 * ph + self.ph[2])])
            ang = np.column_stack([25 * np.sin(0.9 * ph + self.ph[3]), 25 * np.sin(1.1 * ph + self.ph[4]),
                                   15 * np.sin(0.5 * ph + self.ph[5])])
            R = K[:3, :3] @ Rotation.from_euler("xyz", ang, degrees=True).as_matrix()
            centre = transform_points(K, local)
            off = -np.array([(BOARD["cols"] - 2) * BOARD["square_m"] / 2, (BOARD["rows"] - 2) * BOARD["square_m"] / 2, 0])
            out["pattern"] = make_pose(R, centre + R @ off)
        elif kind == "depth_target":
            out["target"] = self._piecewise(t, self.targets)
        elif kind == "background":
            out["knt"] = self._piecewise(t, self.views)
        elif kind == "objcal":
            out["obj"] = self._piecewise(t, self.placements)
        elif self.spec["scenario"] == "occlusion":
            yaw = self.yaw0 + self.omega * t
            Rz = Rotation.from_euler("z", yaw[:, None]).as_matrix()
            T_tt = self.static["turntable"]
            out["turntable"] = make_pose(Rz, np.repeat(T_tt[None, :3, 3], n, 0))
            out["obj"] = compose(out["turntable"], np.repeat(self.T_rest[None], n, 0))
        elif self.spec["scenario"] == "interaction":
            dt = _oscillation(t, self.axes_t, self.omega, self.phases_t)
            dr = _oscillation(t, self.axes_r, self.omega, self.phases_r, ROT_RATIOS)
            R = Rotation.from_rotvec(dr).as_matrix() @ self.R0
            out["obj"] = make_pose(R, self.c0 + dt)
            out["hand"] = compose(out["obj"], np.repeat(self.T_hand_to_obj[None], n, 0))
            if hasattr(self, "T_hand2_to_obj"):
                out["hand2"] = compose(out["obj"], np.repeat(self.T_hand2_to_obj[None], n, 0))
        return out

    def _piecewise(self, t, poses):
        """Static poses in the recording windows, interpolated while being moved in between."""
        from .geometry import interpolate_poses

        knots_t, knots_T = [], []
        for (a, b), T in zip(self.windows, poses):
            knots_t += [a - 1e-3, b + 1e-3]
            knots_T += [T, T]
        knots_t = np.array(knots_t)
        q = np.clip(t, knots_t[0], knots_t[-1])
        return interpolate_poses(knots_t, np.stack(knots_T), q)


# ----------------------------------------------------------------------------------- sensors
def _vicon_noise_mm(rig, speed_mps):
    s = rig.sensor
    return s["vicon_noise_static_mm"] + s["vicon_noise_per_mps_mm"] * np.minimum(speed_mps, 2.0)


def _dropouts(rng, n_frames, n_markers, p_start, p_end, rate_hz: float = 100.0):
    """(N, M) bool, True where a marker is occluded: a two-state Markov chain per marker.
    ``p_start``, ``p_end``: the chances per 10 ms (a frame at 100 Hz) that a marker is lost and
    found again; at ``rate_hz`` a frame lasts :math:`100 / rate` of that, so each becomes
    :math:`1 - (1 - p)^{100 / rate}` per frame, and the dropouts last as long in seconds at any
    rate."""
    if rate_hz != 100.0:
        p_start, p_end = (1.0 - (1.0 - p) ** (100.0 / rate_hz) for p in (p_start, p_end))
    out = np.zeros((n_frames, n_markers), bool)
    state = np.zeros(n_markers, bool)
    for i in range(n_frames):
        u = rng.random(n_markers)
        state = np.where(state, u > p_end, u < p_start)
        out[i] = state
    return out


def vicon_cameras() -> np.ndarray:
    """(8, 3) positions (m, world) of the Vicon MX-T40 cameras: the four corners and the middle of
    each wall of the 6 x 6 m room, 2.6 m high, all aimed at the capture volume over the table."""
    xy = [(-2.8, -2.8), (0.0, -2.9), (2.8, -2.8), (2.9, 0.0), (2.8, 2.8), (0.0, 2.9), (-2.8, 2.8), (-2.9, 0.0)]
    return np.array([[x, y, 2.6] for x, y in xy])


def marker_seen(markers, normals, T_hand, hand_capsules, min_cameras: int = 3,
                min_elevation_deg: float = 10.0) -> np.ndarray:
    """(N, M) bool: marker m of frame n is reconstructed by the Vicon, i.e. at least
    ``min_cameras`` cameras (:func:`vicon_cameras`) see it. A camera sees a marker when

    - the marker faces it: the angle between the surface normal under the marker and the
      direction to the camera is under ``90 - min_elevation_deg`` degrees (the object's own body
      hides the rest of the sphere), and
    - no sphere of the hands (``hand_capsules`` covered by :func:`sixdof.scene.capsule_spheres`,
      posed by ``T_hand`` (N, 4, 4) hand -> world; or lists of both, one per hand) cuts the
      segment from the marker to the camera: for a sphere (c, r), the distance from c to the
      segment is under r.

    ``min_cameras`` = 3 is Vicon Nexus's default minimum of cameras to start a trajectory.
    ``markers``, ``normals``: (N, M, 3), world. Self-occlusion by other parts of the object is
    not modelled (the facing test stands in for it)."""
    cams = vicon_cameras()
    if not isinstance(T_hand, (list, tuple)):
        T_hand, hand_capsules = [T_hand], [hand_capsules]
    sph, radii = [], []
    for T, caps in zip(T_hand, hand_capsules):
        c, r = scene.capsule_spheres(caps)
        sph.append(np.einsum("nij,sj->nsi", T[:, :3, :3], c) + T[:, None, :3, 3])
        radii.append(r)
    sph, radii = np.concatenate(sph, axis=1), np.concatenate(radii)                          # (N, S, 3)
    d = cams[None, None] - markers[:, :, None]                                               # (N, M, C, 3)
    L = np.linalg.norm(d, axis=-1)
    u = d / L[..., None]
    facing = np.einsum("nmi,nmci->nmc", normals, u) > np.sin(np.deg2rad(min_elevation_deg))
    rel = sph[:, None, None] - markers[:, :, None, None]                                     # (N, M, 1, S, 3)
    along = np.clip(np.einsum("nmcsi,nmci->nmcs", np.broadcast_to(rel, rel.shape[:2] + (len(cams),) + rel.shape[3:]),
                              u), 0.0, L[..., None])
    closest = rel - along[..., None] * u[:, :, :, None]
    blocked = (np.linalg.norm(closest, axis=-1) < radii).any(axis=-1)                       # (N, M, C)
    return (facing & ~blocked).sum(axis=-1) >= min_cameras


def simulate_vicon(rig: Rig, motion: SessionMotion, body: ObjectBody | None, t0_phys: float, t_end_phys: float,
                   rate_hz: float, rng):
    """Vicon frames covering [t0, t_end]: per subject, noisy marker trajectories with gaps and the
    segment pose fitted to the visible markers (NaN when fewer than 3). Returns (frames, segments,
    markers) ready for :func:`sixdof.vicon.write_vicon_csv`."""
    f0 = int(np.ceil((t0_phys + rig.vicon_clock_s) * rate_hz))
    f1 = int(np.floor((t_end_phys + rig.vicon_clock_s) * rate_hz))
    frames = np.arange(f0, f1 + 1)
    t = frames / rate_hz - rig.vicon_clock_s - motion.t_start
    P = motion.poses(t)
    subjects = {}
    if "knt" in P:
        subjects["Kinect"] = (compose(P["knt"], np.repeat(inverse(rig.T_knt_to_kntm)[None], len(t), 0)), rig.kinect_markers)
    if "pattern" in P and motion.spec["kind"] in ("pivot", "checkerboard"):
        subjects["Board"] = (compose(P["pattern"], np.repeat(inverse(rig.T_pattern_to_brd)[None], len(t), 0)), rig.board_markers)
    if "target" in P:
        subjects["Target"] = (P["target"], rig.target_markers)
    if body is not None and "obj" in P:
        subjects[body.id] = (compose(P["obj"], np.repeat(inverse(body.T_obj_to_objm)[None], len(t), 0)), body.markers_objm)
    s = rig.sensor
    missing = rng.random(len(t)) < s["vicon_missing_frame"]
    segments, markers = {}, {}
    for name, (T_seg, model) in subjects.items():
        true = np.einsum("nij,mj->nmi", T_seg[:, :3, :3], model) + T_seg[:, None, :3, 3]
        speed = np.linalg.norm(np.gradient(true, 1.0 / rate_hz, axis=0), axis=-1)
        sigma_m = mm_to_m(_vicon_noise_mm(rig, speed)) / np.sqrt(3)  # per axis
        meas = true + rng.normal(size=true.shape) * sigma_m[..., None]
        gone = _dropouts(rng, len(t), len(model), s["vicon_dropout_start"], s["vicon_dropout_end"], rate_hz) | missing[:, None]
        if body is not None and name == body.id and "hand" in P and body.normals_obj is not None:
            # the holding hand hides markers from the Vicon cameras (line of sight, below)
            normals = np.einsum("nij,mj->nmi", P["obj"][:, :3, :3], body.normals_obj)
            hands = [h for h in ("hand", "hand2") if h in P]
            gone |= ~marker_seen(true, normals, [P[h] for h in hands], [motion.hand_capsules] * len(hands),
                                 min_cameras=int(s["vicon_min_cameras"]))
        meas[gone] = np.nan
        seg = np.full((len(t), 4, 4), np.nan)
        for i in range(len(t)):
            ok = ~gone[i]
            if ok.sum() >= 3:
                seg[i] = fit_rigid(model[ok], meas[i, ok])
        segments[f"{name}:{name}"] = seg
        for k in range(len(model)):
            markers[f"{name}:M{k + 1}"] = meas[:, k]
    if motion.spec["kind"] == "pivot":
        true = P["probe_marker"][:, :3, 3]
        speed = np.linalg.norm(np.gradient(true, 1.0 / rate_hz, axis=0), axis=-1)
        meas = true + rng.normal(size=true.shape) * (mm_to_m(_vicon_noise_mm(rig, speed)) / np.sqrt(3))[:, None]
        meas[_dropouts(rng, len(t), 1, s["vicon_dropout_start"], s["vicon_dropout_end"], rate_hz)[:, 0] | missing] = np.nan
        markers["Probe:Tip"] = meas
    return frames, segments, markers


class DepthSensor:
    """The Kinect V2 depth camera: distortion, bias, distance-dependent noise, flying pixels,
    grazing-angle dropouts and retro-reflective marker artefacts."""

    def __init__(self, rig: Rig):
        self.rig = rig
        self.distort = PinholeToDistorted(rig.calib.depth)  # pinhole render -> sensor image
        self.pinhole = self.distort.pinhole
        self.rays = self.distort.rays
        self.ray_norm = np.linalg.norm(self.rays, axis=-1)

    def add_markers(self, z, centres_dpt, radius_m):
        """Depth with the marker spheres drawn in (exact ray-sphere intersections near each marker):
        along the ray :math:`p = s d` the first hit of :math:`|p - c| = r` is
        :math:`s = (d \\cdot c - \\sqrt{(d \\cdot c)^2 - |d|^2 (|c|^2 - r^2)}) / |d|^2`, and z = s."""
        z = z.copy()
        intr = self.rig.calib.depth
        uv, zc = project(centres_dpt, intr)
        for c, (u, v), zz in zip(centres_dpt, uv, zc):
            if not np.isfinite(u) or zz <= 0:
                continue
            w = int(np.ceil(intr.fx * radius_m / zz * 1.5)) + 2
            v0, v1 = max(0, int(v) - w), min(intr.height, int(v) + w + 1)
            u0, u1 = max(0, int(u) - w), min(intr.width, int(u) + w + 1)
            if v0 >= v1 or u0 >= u1:
                continue
            d = self.rays[v0:v1, u0:u1]
            dc = d @ c
            dd = np.sum(d * d, axis=-1)
            disc = dc * dc - dd * (c @ c - radius_m ** 2)
            hit = disc >= 0
            s_hit = np.where(hit, (dc - np.sqrt(np.where(hit, disc, 0))) / dd, np.inf)
            win = z[v0:v1, u0:u1]
            closer = hit & ((win <= 0) | (s_hit < win))
            win[closer] = s_hit[closer]
        return z

    def _sense(self, z, draws, z_span=None, return_mixed: bool = False):
        """Bias, distance-dependent noise, flying pixels, grazing-angle dropouts and motion
        artefacts of a true z-depth image (metres), with the random draws given (so two images
        can share them). ``z_span``: the true depth at the start and the end of the depth
        integration (None for a static scene). A pixel whose surface changes during it (an edge
        moved over it: the two depths differ by more than ``motion_edge_step_m``, or one is
        empty) mixed the phases of two surfaces: it is dropped with probability
        ``motion_edge_invalid`` (the Kinect's phase-consistency filter), else it reads a depth
        between the two, as a flying pixel does. ``return_mixed`` also returns the mask of the
        pixels that mix two surfaces (flying pixels, moving edges)."""
        s, rig = self.rig.sensor, self.rig
        sigma = mm_to_m(s["depth_noise_mm"] + s["depth_noise_per_m2_mm"] * z ** 2)
        out = np.where(z > 0, rig.depth_scale * z + rig.depth_offset_m + draws["noise"] * sigma, 0.0).astype(np.float32)
        # flying pixels at depth discontinuities: a mix of the nearest and farthest neighbour
        k = np.ones((3, 3), np.uint8)
        z32 = z.astype(np.float32)
        hi = cv2.dilate(z32, k)
        lo = -cv2.dilate(-np.where(z32 > 0, z32, 10.0).astype(np.float32), k)
        fly = (hi - lo > 0.05) & (z > 0) & (draws["fly"] < s["flying_pixel_prob"])
        out[fly] = (lo + draws["mix"] * (hi - lo))[fly]
        if z_span is not None:
            za, zb = (np.asarray(x, np.float32) for x in z_span)
            moved = ((za > 0) != (zb > 0)) | ((za > 0) & (zb > 0) & (np.abs(za - zb) > s["motion_edge_step_m"]))
            drop = moved & (draws["fly"] < s["motion_edge_invalid"])
            mixed = moved & ~drop & (za > 0) & (zb > 0)
            out[mixed] = (rig.depth_scale * (za + draws["mix"] * (zb - za)) + rig.depth_offset_m)[mixed]
            out[drop | (moved & ~mixed)] = 0.0
            fly |= moved
        # missing pixels at grazing angles (surface normal from the depth gradient)
        P = (self.rays * z[..., None]).astype(np.float32)
        n = np.cross(np.gradient(P, axis=1), np.gradient(P, axis=0))
        cos = np.abs(np.sum(n * self.rays, -1)) / (np.linalg.norm(n, axis=-1) * self.ray_norm + 1e-12)
        ang = np.rad2deg(np.arccos(np.clip(cos, 0, 1)))
        p_drop = np.clip((ang - s["grazing_start_deg"]) / 15.0, 0, 1)
        out[(draws["graze"] < p_drop) & ~fly] = 0.0
        out[(out < s["depth_min_m"]) | (out > s["depth_max_m"])] = 0.0
        return (out, fly) if return_mixed else out

    def measure(self, z_clean, centres_dpt, radius_m, rng, z_span=None):
        """Sensor depth (mm, uint16) from the true marker-free depth (metres, distorted frame) and
        the marker centres in the depth camera frame. Returns (depth_mm, patches): each patch is
        ``(marker index, v, u, marker-free measurement in mm)`` for the corrupted pixels; the
        marker-free measurement is the same sensor model, with the same random draws, applied to
        the scene without markers, and whether that measurement mixes two surfaces (a flying pixel
        or a moving edge: no marker removal can restore it)."""
        s, rig = self.rig.sensor, self.rig
        z = self.add_markers(z_clean, centres_dpt, radius_m) if len(centres_dpt) else z_clean
        draws = {"noise": rng.standard_normal(z.shape, dtype=np.float32), "fly": rng.random(z.shape, dtype=np.float32),
                 "mix": rng.random(z.shape, dtype=np.float32), "graze": rng.random(z.shape, dtype=np.float32)}
        out = self._sense(z, draws, z_span)
        # the same measurement of the marker-free scene (same random draws), for the truth
        clean_out, clean_mixed = self._sense(z_clean, draws, z_span, return_mixed=True)
        # retro-reflective artefacts around every marker the depth camera sees (within 1 cm)
        patches = []
        H, W = z.shape
        fx = rig.calib.depth.fx
        uv, zm_all = project(centres_dpt, rig.calib.depth) if len(centres_dpt) else (np.zeros((0, 2)), np.zeros(0))
        for m, ((u, v), zm) in enumerate(zip(uv, zm_all)):
            if not np.isfinite(u) or zm <= 0:
                continue
            ui, vi = int(round(u)), int(round(v))
            if not (0 <= ui < W and 0 <= vi < H) or abs(z[vi, ui] - (zm - radius_m)) > 0.01:
                continue  # outside, or hidden behind something
            r = max(2, int(round(mm_to_m(s["marker_patch_mm"]) * fx / zm / 2)))
            v0, v1, u0, u1 = max(0, vi - r), min(H, vi + r + 1), max(0, ui - r), min(W, ui + r + 1)
            sl = (slice(v0, v1), slice(u0, u1))
            u_art = rng.random((v1 - v0, u1 - u0))
            hole = u_art < s["marker_hole_prob"]
            spiked = ~hole & (u_art < s["marker_hole_prob"] + s["marker_spike_prob"])
            spike = np.where(spiked, rng.normal(size=(v1 - v0, u1 - u0)) * mm_to_m(s["marker_spike_sigma_mm"]), 0.0)
            patch = np.where(hole | (out[sl] == 0), 0.0, np.clip(out[sl] + spike, 0, None))
            out[sl] = patch
            vv, uu = (a.ravel() for a in np.mgrid[v0:v1, u0:u1])
            patches.append((m, vv, uu, depth_m_to_mm(clean_out[vv, uu]), clean_mixed[vv, uu]))
        return depth_m_to_mm(out), patches


# ----------------------------------------------------------------------------------- session
_NOT_DRAWN = ("knt", "probe_marker", "probe_tip")


def _render_list(P, i, T_world_to_cam, body_key, mesh_keys=None):
    """``[(body, mesh key, T_key_to_cam)]`` of frame ``i``; bodies: room, table and the keys of
    the motion's poses ``P``, drawn with the meshes ``mesh_keys[body]`` (default: the body's
    name; the object is ``body_key`` and its markers)."""
    keys = {"obj": [body_key, body_key + "__markers"], "pattern": ["board_face", "board_back", "board_markers"],
            "target": ["target", "target_markers"], **(mesh_keys or {})}
    objs = [("room", "room", T_world_to_cam), ("table", "table", T_world_to_cam)]
    for name in sorted(P):
        if name in _NOT_DRAWN:
            continue
        T = T_world_to_cam @ P[name][i]
        objs += [(name, k, T) for k in keys.get(name, [name])]
    return objs


def _constant_bodies(*pose_sets) -> set:
    """Bodies whose pose is the same at every frame of every pose set (room and table always)."""
    names = set.intersection(*[set(P) for P in pose_sets])
    const = {n for n in names if all(np.array_equal(P[n], np.broadcast_to(P[n][0], P[n].shape)) for P in pose_sets)}
    return const | {"room", "table"}


class _Compositor:
    """Renders the bodies that never move once, and per frame only the moving ones, z-composited
    over that background. Exact for a static camera (every session here); with a moving camera
    everything is rendered every frame."""

    def __init__(self, r, light, static_bodies, intr, rgb):
        self.r, self.light, self.static, self.intr, self.rgb = r, light, static_bodies, intr, rgb
        self.bg = None

    def render(self, objs):
        stat = [(k, T) for b, k, T in objs if b in self.static]
        dyn = [(k, T) for b, k, T in objs if b not in self.static]
        if self.bg is None:
            self.bg = self.r.render(stat, self.intr, light=self.light, rgb=self.rgb)
        bg = self.bg
        if not dyn:
            return (bg.rgb.copy() if self.rgb else None), bg.depth.copy()
        fg = self.r.render(dyn, self.intr, light=self.light, rgb=self.rgb)
        take = (fg.depth > 0) & ((bg.depth <= 0) | (fg.depth < bg.depth))
        z = np.where(take, fg.depth, bg.depth)
        if not self.rgb:
            return None, z
        col = bg.rgb.copy()
        col[take] = fg.rgb[take]
        return col, z


def simulate_session(name: str, raw_dir, truth_dir, contact_sheet, seed: int, cfg: dict, meshes_by_id: dict,
                     others: dict | None = None) -> dict:
    """Simulate one session: raw logs into ``raw_dir``, hidden truth into ``truth_dir``, a contact
    sheet PNG. ``cfg`` is the ``simulate`` section of the config; ``meshes_by_id`` maps object ids
    to normalised trimesh meshes; ``others`` the "other" objects' meshes (id -> mesh), the
    clutter and distractors of the lab. Returns a summary dict."""

    spec = parse_session(name)
    rig = make_rig(seed, tuple(cfg["color_size"]), cfg.get("sensor"))
    rng = np.random.default_rng(derive_seed(seed, "session", name))
    body = None
    if "object" in spec:
        body = make_object_body(spec["object"], meshes_by_id[spec["object"]], seed,
                                cfg["markers_per_object"], mm_to_m(cfg["marker_diameter_mm"]))
    durations = dict(cfg["durations_s"])
    durations["depth_target_distances_m"] = cfg["depth_target_distances_m"]
    durations["turntable_deg_s"] = cfg.get("turntable_deg_s", 40.0)
    durations["turntable_offset_mm"] = cfg.get("turntable_offset_mm", [20.0, 40.0])
    with_clutter = spec["kind"] in ("sequence", "background")
    motion = SessionMotion(spec, rig, body, rng, durations, others if with_clutter else None,
                           int(cfg.get("clutter_objects", 4)))
    motion.t_start = float(rng.uniform(100, 5000))  # physical start time of the session
    fps, rate = float(cfg["fps"]), float(cfg["vicon_rate_hz"])
    s = rig.sensor

    # Kinect capture times (physical, relative to the session start)
    t_color = np.concatenate([np.arange(a, b, 1.0 / fps) for a, b in motion.windows])
    t_color = t_color + rng.normal(0, s["capture_jitter_ms"] * 1e-3, len(t_color))
    t_depth = t_color + rig.depth_delay_s + rng.normal(0, s["capture_jitter_ms"] * 1e-3, len(t_color))
    t_lo = min(motion.windows[0][0], t_color.min()) - 0.5
    t_hi = max(motion.windows[-1][1], t_depth.max()) + 0.5

    with atomic.atomic_path(raw_dir) as raw_tmp, atomic.atomic_path(truth_dir) as truth_tmp:
        raw_tmp.mkdir(parents=True)
        truth_tmp.mkdir(parents=True)
        frames, segments, markers = simulate_vicon(rig, motion, body, motion.t_start + t_lo, motion.t_start + t_hi, rate, rng)
        vicon.write_vicon_csv(raw_tmp / "vicon.csv", rate, frames, segments, markers)
        session_info = {"session": name, **{k: v for k, v in spec.items() if k != "params"},
                        "params": spec.get("params", {}), "vicon_rate_hz": rate}
        if spec["kind"] in ("pivot", "checkerboard"):
            session_info["board"] = {**BOARD, "inner_corners": [BOARD["cols"] - 1, BOARD["rows"] - 1]}
        if spec["kind"] == "pivot":
            session_info["corner_index"] = rig.pivot_corners()[spec["corner"]]
            session_info["probe"] = {"length_m": PROBE_LENGTH_M, "marker_diameter_m": PROBE_MARKER_DIAMETER_M}
        if spec["kind"] == "sequence":
            session_info["sequence"] = spec["sequence"]
        if spec["kind"] == "depth_target":
            session_info["target_markers_m"] = rig.target_markers.tolist()  # the target's geometry (known)
        truth = {"session": name, "delta_s": rig.delta_s, "T_knt_to_kntm": rig.T_knt_to_kntm.tolist(),
                 "depth_scale": rig.depth_scale, "depth_offset_m": rig.depth_offset_m,
                 "T_pattern_to_brd": rig.T_pattern_to_brd.tolist(),
                 "corners_brd_m": transform_points(rig.T_pattern_to_brd, rig.corners_pattern()).tolist()}
        if body is not None:
            truth["T_obj_to_objm"] = body.T_obj_to_objm.tolist()
            truth["markers_obj_m"] = body.markers_obj.tolist()
        summary = {"session": name, "vicon_frames": int(len(frames)), "kinect_frames": 0}
        if spec["kind"] != "pivot":
            summary.update(_simulate_kinect(raw_tmp, truth_tmp, contact_sheet, rig, motion, body, t_color, t_depth, rng,
                                            mm_to_m(cfg["marker_diameter_mm"]) / 2))
            if spec["kind"] == "sequence":
                truth["motion"] = motion_stats(motion, t_color, fps)
                if "hidden_share_median" in summary:  # of the object's pixels, in the depth camera
                    truth["hidden_share_median"] = summary["hidden_share_median"]
            truth["n_frames"] = summary["kinect_frames"]
        atomic.write_json(raw_tmp / "session.json", session_info)
        atomic.write_json(truth_tmp / "truth.json", truth)
        if spec["kind"] == "pivot":
            _vicon_contact_sheet(contact_sheet, markers["Probe:Tip"], name)
    return summary


def _setup_renderer(r, rig, body, marker_radius_m, motion=None):
    if not r.has_mesh("room"):
        r.add_mesh("room", scene.room())
        r.add_mesh("table", scene.table())
        r.add_mesh("turntable", scene.turntable())
        r.add_mesh("panel", scene.panel())
        r.add_mesh("hand_rest", scene.hand(curl=0.3))
        face, back = scene.checkerboard(BOARD["cols"], BOARD["rows"], BOARD["square_m"], BOARD["margin_m"])
        r.add_mesh("board_face", face, smooth=False)
        r.add_mesh("board_back", back)
        r.add_mesh("board_markers", scene.marker_spheres(transform_points(inverse(rig.T_pattern_to_brd), rig.board_markers), 0.0047))
        r.add_mesh("target", scene.plane_target())
        r.add_mesh("target_markers", scene.marker_spheres(rig.target_markers, 0.0047))
    if body is not None:  # re-added every session: the key may hold another session's object
        r.add_mesh(_object_key(body), body.mesh)
        r.add_mesh(_object_key(body) + "__markers", scene.marker_spheres(body.markers_obj, marker_radius_m))
    if motion is not None:
        if motion.hand_mesh is not None:
            r.add_mesh("hand", motion.hand_mesh)
            r.add_mesh("hand2", motion.hand_mesh)
        for oid, mesh in motion.others.items():
            if not r.has_mesh(_other_key(oid)):
                r.add_mesh(_other_key(oid), mesh)


def motion_stats(motion, t_color, fps: float) -> dict:
    """Peak speeds and accelerations of the tracked object over the recorded frames (truth only,
    for the docs and reports): translation of its centre (m/s, m/s^2) and rotation (deg/s,
    deg/s^2), from differences at 1 ms."""
    if "obj" not in motion.poses(t_color[:1]):
        return {}
    h = 1e-3
    t = np.asarray(t_color, dtype=np.float64)
    P = [motion.poses(t + k * h)["obj"] for k in (-1, 0, 1)]
    v = (P[2][:, :3, 3] - P[0][:, :3, 3]) / (2 * h)
    a = (P[2][:, :3, 3] - 2 * P[1][:, :3, 3] + P[0][:, :3, 3]) / h ** 2
    Rm = [Rotation.from_matrix(p[:, :3, :3]) for p in P]
    w_prev = (Rm[1] * Rm[0].inv()).as_rotvec() / h
    w_next = (Rm[2] * Rm[1].inv()).as_rotvec() / h
    return {"peak_speed_mps": float(np.linalg.norm(v, axis=1).max()),
            "peak_accel_mps2": float(np.linalg.norm(a, axis=1).max()),
            "peak_angular_speed_dps": float(np.rad2deg(np.linalg.norm((w_prev + w_next) / 2, axis=1).max())),
            "peak_angular_accel_dps2": float(np.rad2deg(np.linalg.norm((w_next - w_prev) / h, axis=1).max())),
            "peak_speed_mm_per_frame": float(m_to_mm(np.linalg.norm(v, axis=1).max()) / fps)}


def _exposure_offsets(motion, body, t, exposure_s: float, intr, T_world_to_cam, max_samples: int = 3):
    """Sample times spanning an exposure of ``exposure_s`` centred on ``t`` (offsets from ``t``,
    s), and the residual blur (px, 2-vector) each sample stands for. The object's bounding box
    moves by ``d`` px on the image during the exposure: ``n = min(max_samples, ceil(|d| / 1.5))``
    samples, each smeared over ``d / n`` (:func:`_smear`). One sample, no smear, when it moves
    less than 1.5 px."""
    if body is None or exposure_s <= 0:
        return np.zeros(1), np.zeros(2)
    P = motion.poses(np.array([t - exposure_s / 2, t + exposure_s / 2]))
    if "obj" not in P or np.array_equal(P["obj"][0], P["obj"][1]):
        return np.zeros(1), np.zeros(2)
    box = trimesh.bounds.corners(body.mesh.bounds)
    uv = [project(transform_points(T_world_to_cam @ P["obj"][k], box), intr)[0] for k in (0, 1)]
    d = uv[1] - uv[0]
    longest = float(np.nanmax(np.linalg.norm(d, axis=1)))
    n = int(np.clip(np.ceil(longest / 1.5), 1, max_samples))
    if n == 1:
        return np.zeros(1), np.zeros(2)
    step = d[np.nanargmax(np.linalg.norm(d, axis=1))] / n
    return (np.arange(n) + 0.5) / n * exposure_s - exposure_s / 2, step


def _smear(img, changed, step_px):
    """Box blur of ``img`` along ``step_px`` (a line kernel of that length and direction), applied
    to the pixels near ``changed`` (where the exposure's samples differ): the motion between two
    samples, spread as the exposure would have."""
    L = float(np.hypot(*step_px))
    if L < 1.0 or not changed.any():
        return img
    half = int(np.ceil(L / 2))
    k = np.zeros((2 * half + 1, 2 * half + 1), np.float32)
    for a in np.linspace(-0.5, 0.5, 4 * half + 1):
        k[int(round(half + a * step_px[1])), int(round(half + a * step_px[0]))] += 1.0
    k /= k.sum()
    out = cv2.filter2D(img, -1, k, borderType=cv2.BORDER_REPLICATE)
    near = cv2.dilate(changed.astype(np.uint8), np.ones((2 * half + 1, 2 * half + 1), np.uint8)) > 0
    return np.where(near[..., None], out, img)


def _object_key(body) -> str:
    return f"sim_object_{body.id}"


def _simulate_kinect(raw, truth_dir, contact_sheet, rig, motion, body, t_color, t_depth, rng, marker_radius_m):
    """The Kinect streams of a session: colour and depth frames, timestamps, factory calibration,
    and the truth of every frame (poses, marker patches)."""
    from .render import Light, get_renderer

    r = get_renderer()
    _setup_renderer(r, rig, body, marker_radius_m, motion)
    calib = rig.calib
    kinect.write_calibration(raw / "kinect" / "calibration.json", calib)
    s = rig.sensor
    tick = kinect.TICK_S

    def ticks(t):
        return np.rint((motion.t_start + t + rig.kinect_clock_s + rng.normal(0, s["timestamp_jitter_ms"] * 1e-3, len(t))) / tick).astype(np.int64)

    kinect.write_timestamps(raw / "kinect" / "timestamps.csv", {"color": ticks(t_color), "depth": ticks(t_depth)})
    Pc, Pd = motion.poses(t_color), motion.poses(t_depth)
    sensor = DepthSensor(rig)
    T_dpt_to_knt = calib.T_depth_to_color
    light = Light(direction_cam=(0.3, 0.8, 0.6), intensity=3.0, ambient=0.4)
    n = len(t_color)
    gt_color = np.full((n, 4, 4), np.nan)
    gt_depth = np.full((n, 4, 4), np.nan)
    patch_rows = []
    sheet_color, sheet_depth = [], []
    pick = set(np.linspace(0, n - 1, min(n, 6)).round().astype(int).tolist())
    key = _object_key(body) if body else ""
    static = _constant_bodies(Pc, Pd)
    if "knt" not in static:  # a moving camera: nothing stands still in its images
        static = set()
    color_cam = _Compositor(r, light, static, calib.color, rgb=True)
    depth_cam = _Compositor(r, light, static, sensor.pinhole, rgb=False)
    pool, writes = ThreadPoolExecutor(max_workers=1), []  # PNG encoding overlaps rendering
    mk = motion.mesh_keys
    exposure_s, integration_s = ms_to_s(s["color_exposure_ms"]), ms_to_s(s["depth_integration_ms"])
    blur_samples = []
    hidden, alone = np.full(n, np.nan), None  # alone: (pose, depth) of the object rendered alone
    for i in range(n):
        T_w2c = inverse(Pc["knt"][i])
        # motion blur: the average of the image over the exposure, centred on the capture time
        offsets, step = _exposure_offsets(motion, body, t_color[i], exposure_s, calib.color, T_w2c)
        blur_samples.append(len(offsets))
        if len(offsets) == 1:
            col, _ = color_cam.render(_render_list(Pc, i, T_w2c, key, mk))
        else:
            Ps = motion.poses(t_color[i] + offsets)
            cols = [color_cam.render(_render_list(Ps, j, T_w2c, key, mk))[0].astype(np.float32)
                    for j in range(len(offsets))]
            changed = np.any([np.any(c != cols[0], axis=-1) for c in cols[1:]], axis=0)
            col = _smear(np.mean(cols, axis=0), changed, step)
        noise = rng.standard_normal(col.shape, dtype=np.float32) * np.float32(s["color_noise"])
        col = np.clip(col + noise, 0, 255).astype(np.uint8)
        writes.append(pool.submit(kinect.write_color, kinect.frame_path(raw, "color", i), col))
        T_w2d = inverse(T_dpt_to_knt) @ inverse(Pd["knt"][i])
        objs_d = [o for o in _render_list(Pd, i, T_w2d, key, mk) if not o[1].endswith("markers")]
        z_scene = depth_cam.render(objs_d)[1]
        z_clean = sensor.distort(z_scene)
        if body is not None and motion.spec["kind"] == "sequence":
            T_o2d_i = T_w2d @ Pd["obj"][i]
            if alone is None or not np.array_equal(alone[0], T_o2d_i):  # a still object: rendered once
                alone = (T_o2d_i, r.render([(key, T_o2d_i)], sensor.pinhole, rgb=False).depth)
            hidden[i] = hidden_share(alone[1], z_scene)
        # time-of-flight: the phase images of one depth frame span the integration time; where a
        # moving edge passes during it they mix two surfaces (see DepthSensor._sense)
        z_span = None
        if len(_exposure_offsets(motion, body, t_depth[i], integration_s, sensor.pinhole, T_w2d)[0]) > 1:
            Ps = motion.poses(t_depth[i] + np.array([-integration_s / 2, integration_s / 2]))
            z_span = [sensor.distort(depth_cam.render([o for o in _render_list(Ps, j, T_w2d, key, mk)
                                                        if not o[1].endswith("markers")])[1]) for j in (0, 1)]
        centres = np.zeros((0, 3))
        if body is not None:
            T_o2d = T_w2d @ Pd["obj"][i]
            centres = transform_points(T_o2d, body.markers_obj)
            gt_color[i] = T_w2c @ Pc["obj"][i]
            gt_depth[i] = T_o2d
        depth_mm, patches = sensor.measure(z_clean, centres, marker_radius_m, rng, z_span)
        writes.append(pool.submit(kinect.write_depth, kinect.frame_path(raw, "depth", i), depth_mm))
        for m, vv, uu, clean_mm, mixed in patches:
            patch_rows.append(np.column_stack([np.full(len(vv), i), np.full(len(vv), m), vv, uu, clean_mm, depth_mm[vv, uu],
                                               mixed]))
        if i in pick:
            sheet_color.append(col)
            sheet_depth.append(depth_mm)
    for w in writes:
        w.result()
    pool.shutdown()
    patches = np.concatenate(patch_rows).astype(np.int64) if patch_rows else np.zeros((0, 7), np.int64)
    with atomic.atomic_path(truth_dir / "frames.npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, t_color_phys_s=t_color + motion.t_start, t_depth_phys_s=t_depth + motion.t_start,
                                T_obj_to_knt=gt_color, T_obj_to_dpt=gt_depth,
                                T_knt_to_vcn=Pc["knt"], marker_patches=patches, hidden_share=hidden,
                                marker_patch_columns=np.array(["frame", "marker", "v", "u", "clean_mm", "raw_mm",
                                                               "mixed"]))
    _contact_sheet(contact_sheet, sheet_color, sheet_depth)
    out = {"hidden_share_median": float(np.nanmedian(hidden))} if np.isfinite(hidden).any() else {}
    return {**out, "kinect_frames": n, "marker_patch_pixels": int(len(patches)),
            "blurred_frames": int(np.sum(np.array(blur_samples) > 1)),
            "max_blur_samples": int(max(blur_samples, default=1))}


def hidden_share(object_depth_m, scene_depth_m, tolerance_m: float = 0.005) -> float:
    r"""The share of the object's pixels that something in front hides (truth only): of the pixels
    :math:`u` where the object rendered alone has depth :math:`z_o(u) > 0`, those where the whole
    scene's depth (object included) :math:`z_s(u)` is nearer, :math:`0 < z_s(u) < z_o(u) - \tau`
    (``tolerance_m``, m). NaN where the object is not in view."""
    zo, zs = np.asarray(object_depth_m), np.asarray(scene_depth_m)
    on = zo > 0
    if not on.any():
        return float("nan")
    return float(np.mean((zs[on] > 0) & (zs[on] < zo[on] - tolerance_m)))


def _contact_sheet(path, colors, depths, tile_w=320):
    rows = []
    for col, dep in zip(colors, depths):
        h = int(round(col.shape[0] * tile_w / col.shape[1]))
        a = cv2.resize(col, (tile_w, h), interpolation=cv2.INTER_AREA)
        b = cv2.resize(colourise_depth(dep), (int(round(dep.shape[1] * h / dep.shape[0])), h), interpolation=cv2.INTER_NEAREST)
        rows.append(np.concatenate([a, b], axis=1))
    img = np.concatenate(rows, axis=0)
    write_png(path, img)


def _vicon_contact_sheet(path, probe_xyz_m, title):
    """The pivot session has no Kinect frames: plot the probe marker's path instead."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = m_to_mm(probe_xyz_m[np.all(np.isfinite(probe_xyz_m), axis=1)])
    fig, ax = plt.subplots(1, 2, figsize=(8, 4))
    ax[0].plot(p[:, 0], p[:, 1], ".", ms=1)
    ax[0].set(xlabel="x (mm)", ylabel="y (mm)", title=f"{title}: probe marker (top)", aspect="equal")
    ax[1].plot(p[:, 0], p[:, 2], ".", ms=1)
    ax[1].set(xlabel="x (mm)", ylabel="z (mm)", title="side", aspect="equal")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(path).with_name(f".{Path(path).name}.tmp.png")
    fig.savefig(tmp, dpi=80)
    plt.close(fig)
    tmp.replace(path)


def run_session_job(session: str, mesh_paths, raw_dir, truth_dir, contact_sheet, seed: int, cfg: dict,
                    other_meshes: dict | None = None) -> dict:
    """The Snakemake job: load the session's mesh (if any) and the "other" objects' meshes
    (``other_meshes``: id -> mesh file; the lab's clutter), and simulate it."""
    from .meshes import load_mesh

    spec = parse_session(session)
    meshes_by_id = {}
    if "object" in spec:
        if len(mesh_paths) != 1:
            raise ValueError(f"session {session}: expected the mesh of {spec['object']!r}")
        meshes_by_id[spec["object"]] = load_mesh(mesh_paths[0])
    others = {}
    if spec["kind"] in ("sequence", "background"):
        others = {oid: load_mesh(path) for oid, path in (other_meshes or {}).items()}
    return simulate_session(session, raw_dir, truth_dir, contact_sheet, seed, cfg, meshes_by_id, others)


def run_sessions_job(sessions, mesh_paths, raw_dirs, truth_dirs, contact_sheets, seed: int, cfg: dict,
                     other_meshes: dict | None = None, log=None) -> list:
    """The Snakemake job of a batch of sessions (one object's, or the calibration sessions), one
    after the other in this process: :func:`run_session_job` for each, ``raw_dirs[k]``,
    ``truth_dirs[k]`` and ``contact_sheets[k]`` the outputs of ``sessions[k]`` (each written
    atomically by :func:`simulate_session`). The process's imports, OpenGL probe and renderer
    (with the lab's textures) are set up once instead of once per session, and the files written
    are the same: measured on six of dog's sessions, 38.0 s in one process against 58.2 s in six,
    byte-identical folders (docs/raw_formats.md). That needs a draw order that does not depend on
    the process's history (:func:`sixdof.render._deterministic_draw_order`): without it, lego's
    ``occlusion_h_45`` differed in one pixel of every colour frame in the whole default batch.
    ``mesh_paths``: the mesh of the batch's object (empty for the calibration sessions; one path
    alone is taken as that list). Returns the sessions' summaries."""
    mesh_paths = [mesh_paths] if isinstance(mesh_paths, (str, os.PathLike)) else list(mesh_paths)
    n = len(sessions)
    if not (len(raw_dirs) == len(truth_dirs) == len(contact_sheets) == n):
        raise ValueError(f"{n} sessions but {len(raw_dirs)} raw, {len(truth_dirs)} truth and "
                         f"{len(contact_sheets)} contact-sheet outputs")
    summaries = []
    for session, raw, truth, sheet in zip(sessions, raw_dirs, truth_dirs, contact_sheets):
        needs_mesh = "object" in parse_session(session)
        summaries.append(run_session_job(session, mesh_paths if needs_mesh else [], raw, truth, sheet, seed, cfg,
                                         other_meshes))
        if log is not None:
            log.info("%s: %s", session, summaries[-1])
    return summaries
