"""The capture stages: raw logs in, calibration results out (one JSON per estimated quantity, with
its residuals). Each function is one Snakemake job; the estimators are in
:mod:`sixdof.calibration` and :mod:`sixdof.sync`.

Frames: ``vcn`` Vicon world, ``kntm`` Kinect marker body, ``knt`` Kinect colour camera, ``dpt``
Kinect depth camera, ``brd`` board marker body, ``pattern`` the printed checkerboard, ``objm`` object
marker body, ``obj`` mesh. All chains follow the paper:
``T_obj_to_knt = T_kntm_to_knt @ inv(T_kntm_to_vcn) @ T_objm_to_vcn @ T_obj_to_objm``.
"""
from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from . import atomic, kinect, vicon
from .calibration import (
    CalibrationError,
    apply_depth_correction,
    board_from_corners,
    detect_checkerboard,
    fit_depth_correction,
    fit_sphere,
    icp_candidates,
    icp_point_to_plane,
    solve_pnp,
)
from .camera import depth_mm_to_m, depth_to_points, normalized_rays, project
from .formats import read_json
from .geometry import inverse, m_to_mm, make_pose, mm_to_m, pose_from_euler, s_to_ms, transform_points
from .images import write_png

log = logging.getLogger("sixdof.capture")


def session_info(session_dir) -> dict:
    """``session.json`` of a session folder, checked against ``schemas/session.schema.yaml`` and
    against its folder: the folder's name fixes the session, its kind, its object and its
    sequence (a description that disagrees is rejected, never trusted over the folder); a
    sequence's scenario and params must be those of its name (:func:`sixdof.scenarios.parse_sequence`)."""
    from .plan import parse_session

    session_dir = Path(session_dir)
    p = session_dir / "session.json"
    info = read_json(p, "session", CalibrationError, "session description")
    name = session_dir.name
    if info["session"] != name:
        raise CalibrationError(f"{p}: key 'session': {info['session']!r} does not match the folder name {name!r}")
    try:
        spec = parse_session(name)
    except ValueError as exc:
        raise CalibrationError(f"{p}: the folder name is not a session name (calib_pivot_<k>, calib_checkerboard, "
                               f"calib_depth_target, calib_background, <object>-objcal, <object>-<sequence>): {exc}") from None
    kind = spec["kind"]
    if info["kind"] != kind:
        raise CalibrationError(f"{p}: key 'kind': {info['kind']!r}, but the folder name {name!r} is a {kind!r} session")
    if "object" in spec and info.get("object") != spec["object"]:
        raise CalibrationError(f"{p}: key 'object': {info.get('object')!r} does not match the folder name {name!r}")
    if kind == "sequence":
        seq = spec["sequence"]
        if info.get("sequence") != seq:
            raise CalibrationError(f"{p}: key 'sequence': {info.get('sequence')!r} does not match the folder name "
                                   f"{name!r} (expected {seq!r})")
        if info.get("scenario", spec["scenario"]) != spec["scenario"]:
            raise CalibrationError(f"{p}: key 'scenario': {info['scenario']!r}, but {seq!r} is a {spec['scenario']!r} sequence")
        for k, v in (info.get("params") or {}).items():
            if k in spec["params"] and spec["params"][k] != v:
                raise CalibrationError(f"{p}: key 'params.{k}': {v!r}, but the sequence {seq!r} has {spec['params'][k]!r}")
    if kind == "pivot":
        nc, nr = info["board"]["inner_corners"]
        if info["corner_index"] >= nc * nr:
            raise CalibrationError(f"{p}: key 'corner_index': {info['corner_index']}, expected below {nc * nr} "
                                   f"(the board's {nc}x{nr} inner corners)")
    return info


def _load_json(path) -> dict:
    return read_json(path, error=CalibrationError)


def _pose(d) -> np.ndarray:
    return np.array(d, dtype=np.float64)


# ------------------------------------------------------------------------------- ingest
def ingest_session(session_dir, out_json) -> dict:
    """Parse and validate every raw file of a session; write a summary (frames, gaps, rates)."""
    session_dir = Path(session_dir)
    info = session_info(session_dir)
    subjects = {"pivot": ["Board", "Probe"], "checkerboard": ["Kinect", "Board"], "depth_target": ["Kinect", "Target"],
                "background": ["Kinect"]}
    need = subjects.get(info["kind"], ["Kinect", info.get("object", "")])
    vl = vicon.read_vicon_csv(session_dir / "vicon.csv", require_subjects=need)
    summary = {"session": info["session"], "kind": info["kind"], "vicon_rate_hz": vl.rate_hz,
               "vicon_frames": int(len(vl.frames)), "vicon_duration_s": float(vl.times_s[-1] - vl.times_s[0]),
               "segment_valid_fraction": {k: float(np.isfinite(v[:, 0, 0]).mean()) for k, v in vl.segments.items()},
               "marker_gap_fraction": {k: float(np.isnan(v[:, 0]).mean()) for k, v in vl.markers.items()}}
    if (session_dir / "kinect").exists():
        rec = kinect.open_recording(session_dir)
        for i in range(rec.n_frames("color")):
            rec.color(i)
            rec.depth_mm(i)
        t = rec.times_s["color"]
        summary.update({"kinect_frames": rec.n_frames("color"), "kinect_fps": float(1.0 / np.median(np.diff(t))) if len(t) > 1 else None,
                        "color_depth_lag_ms": float(s_to_ms(np.median(rec.times_s["depth"] - t)))})
    atomic.write_json(out_json, summary)
    return summary


def ingest_sessions(session_dirs, out_jsons, log=None) -> list:
    """The Snakemake job of a batch of sessions (one object's, or the rig's calibration
    sessions): :func:`ingest_session` for each, ``out_jsons[k]`` the summary of
    ``session_dirs[k]``. Every session is checked even after one fails, and the error raised
    then names each damaged session's file and what is wrong with it, so one run lists all of a
    recording's faults (Snakemake then removes the batch's outputs). Returns the summaries."""
    if len(session_dirs) != len(out_jsons):
        raise ValueError(f"{len(session_dirs)} sessions but {len(out_jsons)} summary outputs")
    summaries, faults = [], []
    for d, out in zip(session_dirs, out_jsons):
        try:
            summaries.append(ingest_session(d, out))
        except ValueError as exc:  # the format errors (vicon, kinect, calibration) are ValueErrors
            faults.append(str(exc))
            continue
        if log is not None:
            log.info("%s: %s", d, summaries[-1])
    if faults:
        raise ValueError(f"{len(faults)} of {len(out_jsons)} sessions failed their checks:\n" + "\n".join(faults))
    return summaries


# -------------------------------------------------------------------------------- pivot
def pivot_calibration(pivot_dirs, out_json) -> dict:
    """Per pivot session: probe-marker positions in the (static) board frame, a robust sphere fit
    whose centre is the corner; then the printed pattern placed in the board frame from the
    calibrated corners."""
    corners, rows, board = [], [], None
    for d in pivot_dirs:
        info = session_info(d)
        vl = vicon.read_vicon_csv(Path(d) / "vicon.csv", require_subjects=["Board", "Probe"])
        T_b = vl.segment("Board")
        tip = vl.markers["Probe:Tip"]
        ok = np.isfinite(T_b[:, 0, 0]) & np.isfinite(tip[:, 0])
        if ok.sum() < 10:
            raise CalibrationError(f"{d}: only {ok.sum()} frames with both the board and the probe tracked")
        p_brd = np.einsum("nji,nj->ni", T_b[ok, :3, :3], tip[ok] - T_b[ok, :3, 3])  # inv(T_b) applied
        try:
            fit = fit_sphere(p_brd)
        except CalibrationError as exc:
            raise CalibrationError(f"{d}: {exc}") from None
        L = info["probe"]["length_m"]
        board = info["board"]
        corners.append((info["corner_index"], fit["centre"]))
        rows.append({"session": info["session"], "corner_index": info["corner_index"],
                     "corner_brd_m": fit["centre"].tolist(), "radius_m": fit["radius"],
                     "radius_error_mm": float(m_to_mm(abs(fit["radius"] - L))), "fit_rms_mm": float(m_to_mm(fit["rms"])),
                     "n_inliers": fit["n_inliers"], "n_points": fit["n_points"]})
    nc, nr = board["inner_corners"]
    s = board["square_m"]
    grid = np.array([[(k % nc) * s, (k // nc) * s, 0.0] for k in range(nc * nr)])
    idx = [c for c, _ in corners]
    T, rms = board_from_corners(grid[idx], np.stack([c for _, c in corners]))
    out = {"corners": rows, "T_pattern_to_brd": T.tolist(), "board_fit_rms_mm": float(m_to_mm(rms)),
           "mean_radius_error_mm": float(np.mean([r["radius_error_mm"] for r in rows])),
           "board": board, "corners_pattern_m": grid.tolist()}
    atomic.write_json(out_json, out)
    return out


# ------------------------------------------------------------------------ board corners
def detect_board_corners(session_dir, out_npz, min_frames: int = 10) -> dict:
    """Checkerboard corners in every colour frame of the board session (sub-pixel)."""
    info = session_info(session_dir)
    rec = kinect.open_recording(session_dir)
    inner = tuple(info["board"]["inner_corners"])
    n = rec.n_frames("color")
    px = np.full((n, inner[0] * inner[1], 2), np.nan)
    found = np.zeros(n, bool)
    for i in range(n):
        c = detect_checkerboard(rec.color(i), inner)
        if c is not None:
            px[i], found[i] = c, True
    if found.sum() < min_frames:
        raise CalibrationError(f"{session_dir}: the board was detected in {found.sum()} of {n} colour frames "
                               f"(need {min_frames})")
    with atomic.atomic_path(out_npz) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, corners_px=px, found=found, t_kinect_s=rec.times_s["color"])
    return {"frames": n, "detected": int(found.sum())}


def _board_inputs(corners_npz, pivot_json, session_dir):
    d = np.load(corners_npz)
    piv = _load_json(pivot_json)
    found = d["found"]
    vl = vicon.read_vicon_csv(Path(session_dir) / "vicon.csv", require_subjects=["Kinect", "Board"])
    calib = kinect.read_calibration(Path(session_dir) / "kinect" / "calibration.json")
    return (d["t_kinect_s"][found], d["corners_px"][found], vl, _pose(piv["T_pattern_to_brd"]),
            np.array(piv["corners_pattern_m"]), calib)


def synchronisation(corners_npz, pivot_json, session_dir, out_json, search_s: float = 0.5) -> dict:
    from .sync import find_offset

    t_k, px, vl, T_pat, grid, calib = _board_inputs(corners_npz, pivot_json, session_dir)
    res = find_offset(t_k, px, vl, T_pat, grid, calib.color, search_s=search_s)
    res["n_frames"] = int(len(t_k))
    atomic.write_json(out_json, res)
    return res


def kinect_calibration(corners_npz, pivot_json, sync_json, session_dir, out_json) -> dict:
    """``T_kntm_to_knt`` by PnP over the board frames at the synchronised times, refined by
    Levenberg-Marquardt, leaving out the frames whose corners disagree with the joint PnP over
    all of them (:func:`sixdof.sync.consistent_board_frames`); reports the reprojection RMSE and
    the frames left out."""
    from .sync import consistent_board_frames

    t_k, px, vl, T_pat, grid, calib = _board_inputs(corners_npz, pivot_json, session_dir)
    delta = _load_json(sync_json)["delta_s"]
    keep, posed, X = consistent_board_frames(delta, t_k, px, vl, T_pat, grid, calib.color)
    T, rmse, res = solve_pnp(X[keep].reshape(-1, 3), px[keep].reshape(-1, 2), calib.color.K, calib.color.dist)
    out = {"T_kntm_to_knt": T.tolist(), "reprojection_rmse_px": rmse,
           "reprojection_p95_px": float(np.percentile(res, 95)), "n_frames": int(keep.sum()),
           "n_points": int(len(res)), "rejected_frames": [int(i) for i in np.nonzero(posed & ~keep)[0]],
           "delta_s": delta}
    atomic.write_json(out_json, out)
    return out


# --------------------------------------------------------------------- the Vicon chains
class Chain:
    """The rig's calibrated chain for one session: poses of a marker body in the colour camera."""

    def __init__(self, session_dir, kinect_json, sync_json, smooth_s: float = 0.0, smooth_order: int = 2,
                 smooth_candidates=None):
        """``smooth_s``, ``smooth_order``: half-window (s) and degree of the local polynomial fit
        of the tracked body's Vicon trajectory (:func:`sixdof.vicon.segment_at`); 0 interpolates
        the raw samples. ``smooth_candidates`` ((half-window s, degree), ...; None or empty: the
        fixed fit above): the fit is instead chosen per body by cross-validation on its own
        Vicon samples over the Kinect recording's span, apart for the translation and the
        rotation (:meth:`smoothing`; a fit chosen before can be given, :meth:`use_fit`)."""
        self.smooth_s, self.smooth_order = float(smooth_s), int(smooth_order)
        self.smooth_candidates = [(float(h), int(o)) for h, o in (smooth_candidates or [])]
        self._chosen: dict = {}
        self.dir = Path(session_dir)
        self.info = session_info(session_dir)
        self.log = vicon.read_vicon_csv(self.dir / "vicon.csv", require_subjects=["Kinect"])
        self.T_kntm_to_knt = _pose(_load_json(kinect_json)["T_kntm_to_knt"])
        self.delta = _load_json(sync_json)["delta_s"]

    def smoothing(self, subject: str) -> dict:
        """The local fit of ``subject``'s trajectory: ``{"translation": (s, degree), "rotation":
        (s, degree)}``, with the cross-validation ``scores`` when chosen
        (:func:`sixdof.vicon.choose_smoothing`). The choice covers the Vicon samples over every
        colour and depth frame of the recording, so the ground truth and the packaging (which
        reads the poses at the depth frames) choose alike."""
        if not self.smooth_candidates:
            return {"translation": (self.smooth_s, self.smooth_order), "rotation": (self.smooth_s, self.smooth_order)}
        if subject not in self._chosen:
            times = kinect.open_recording(self.dir).times_s
            t = np.concatenate([np.asarray(v, dtype=np.float64) for v in times.values()]) + self.delta
            self._chosen[subject] = vicon.choose_smoothing(
                self.log.times_s, self.log.segment(subject), self.smooth_candidates,
                self.log.reconstructed_markers(subject.split(":")[0]), (float(t.min()), float(t.max())))
        return self._chosen[subject]

    def use_fit(self, subject: str, fit: dict) -> None:
        """Take ``fit`` (``{"translation": (s, degree), "rotation": (s, degree)}``, chosen before:
        the ground truth's, :func:`sixdof.ground_truth.read_fit`) as ``subject``'s
        :meth:`smoothing` instead of choosing it again. Each part must be one of the candidates
        (the fixed fit where there are none), else a ``ValueError`` saying which."""
        allowed = self.smooth_candidates or [(self.smooth_s, self.smooth_order)]
        chosen = {k: (float(fit[k][0]), int(fit[k][1])) for k in ("translation", "rotation")}
        off = {k: v for k, v in chosen.items() if v not in allowed}
        if off:
            raise ValueError(f"{subject}'s fit {off} (half-window s, degree) is not one of {allowed}")
        self._chosen[subject] = chosen

    def body_to_knt(self, subject: str, t_kinect_s, max_gap_s=None):
        """``T_body_to_knt`` at Kinect times, with validity (both bodies tracked around t)."""
        t = np.asarray(t_kinect_s) + self.delta
        T_k, ok_k = self.log.segment_at("Kinect", t, max_gap_s, average_if_static=True)
        fit = self.smoothing(subject)
        (smooth_s, order), rot = fit["translation"], fit["rotation"]
        T_b, ok_b = self.log.segment_at(subject, t, max_gap_s, smooth_s=smooth_s, order=order, rot_smooth=rot)
        ok = ok_k & ok_b
        out = np.full((len(t), 4, 4), np.nan)
        if ok.any():
            out[ok] = self.T_kntm_to_knt @ inverse(T_k[ok]) @ T_b[ok]
        return out, ok


    def markers_in_knt(self, subject: str, t_kinect_s, max_gap_s=None):
        """Marker centres of ``subject`` in the colour camera at Kinect times, ``(F, M, 3)``; NaN
        where a marker's trajectory has a gap around the time or the Kinect is not tracked."""
        t = np.asarray(t_kinect_s, dtype=np.float64) + self.delta
        gap = 2.0 / self.log.rate_hz if max_gap_s is None else max_gap_s
        T_k, ok_k = self.log.segment_at("Kinect", t, gap, average_if_static=True)
        tv = self.log.times_s
        out = []
        for traj in self.log.subject_markers(subject).values():
            ok = np.isfinite(traj[:, 0])
            p = np.full((len(t), 3), np.nan)
            if ok.sum() >= 2:
                tk, xk = tv[ok], traj[ok]
                j = np.clip(np.searchsorted(tk, t), 1, len(tk) - 1)
                good = (t >= tk[0]) & (t <= tk[-1]) & (tk[j] - tk[j - 1] <= gap + 1e-9)
                for a in range(3):
                    p[good, a] = np.interp(t[good], tk, xk[:, a])
            out.append(p)
        P = np.stack(out, axis=1)
        res = np.full_like(P, np.nan)
        for f in np.nonzero(ok_k)[0]:
            res[f] = transform_points(self.T_kntm_to_knt @ inverse(T_k[f]), P[f])
        return res


# --------------------------------------------------------------------- depth correction
def depth_correction(session_dir, kinect_json, sync_json, out_json, edge_margin_m: float = 0.04) -> dict:
    """Fit :math:`z = a z_m + b` on the planar target (its face is the plane z = 0 of the
    ``Target`` subject, of half-size given by its markers), seen at several distances."""
    ch = Chain(session_dir, kinect_json, sync_json)
    rec = kinect.open_recording(session_dir)
    calib = rec.calibration
    half = np.abs(np.array(ch.info["target_markers_m"]))[:, :2].max() - edge_margin_m
    T_t2c, ok = ch.body_to_knt("Target", rec.times_s["depth"])
    rays = normalized_rays(calib.depth)
    ray3 = np.concatenate([rays, np.ones(rays.shape[:2] + (1,))], axis=-1)
    T_c2d = inverse(calib.T_depth_to_color)
    zm_all, zt_all = [], []
    for i in np.nonzero(ok)[0]:
        T = T_c2d @ T_t2c[i]                        # target face -> depth camera
        n, p0 = T[:3, 2], T[:3, 3]
        denom = ray3 @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            z_true = (p0 @ n) / denom
        hit = ray3 * z_true[..., None]
        local = (hit - p0) @ T[:3, :3]                # in the target frame
        on = (np.abs(local[..., 0]) < half) & (np.abs(local[..., 1]) < half) & (z_true > 0)
        zm = depth_mm_to_m(rec.depth_mm(i))
        sel = on & (zm > 0) & (np.abs(zm - z_true) < 0.05)
        zm_all.append(zm[sel])
        zt_all.append(z_true[sel])
    if not zm_all:
        raise CalibrationError(f"{session_dir}: no depth frame with the target tracked")
    fit = fit_depth_correction(np.concatenate(zm_all), np.concatenate(zt_all))
    zt = np.concatenate(zt_all)
    fit.update({"rms_mm": float(m_to_mm(fit.pop("rms_m"))), "distance_range_m": [float(zt.min()), float(zt.max())],
                "n_frames": int(ok.sum())})
    atomic.write_json(out_json, fit)
    return fit


# --------------------------------------------------------------------- object calibration
def _cube_rotations():
    """The 24 rotations of the cube group (axis-aligned orientations)."""
    return list(Rotation.create_group("O").as_matrix())


def object_points(rec, chain, subject, i, calib, correction, diameter_m, marker_window_px=6):
    """Observed object points (colour camera frame) in depth frame ``i``: inside a sphere around
    the marker body, minus the support plane and the pixels near markers."""
    T_objm_knt, ok = chain.body_to_knt(subject, rec.times_s["depth"][i:i + 1])
    if not ok[0]:
        return None, None
    d = apply_depth_correction(depth_mm_to_m(rec.depth_mm(i)), correction)
    # blank the retro-reflective marker patches: the markers' positions come from the Vicon
    mk = chain.markers_in_knt(subject, rec.times_s["depth"][i:i + 1])[0]
    mk = mk[np.isfinite(mk).all(axis=1)]
    if len(mk):
        uv, _ = project(transform_points(inverse(calib.T_depth_to_color), mk), calib.depth)
        w = marker_window_px
        for u, v in uv[np.isfinite(uv).all(axis=1)]:
            u0, v0 = max(0, int(u) - w), max(0, int(v) - w)
            d[v0:int(v) + w + 1, u0:int(u) + w + 1] = 0
    pts_d, _ = depth_to_points(d, calib.depth)
    pts = transform_points(calib.T_depth_to_color, pts_d)
    c = T_objm_knt[0][:3, 3]
    r = np.linalg.norm(pts - c, axis=1)
    inner, ring = pts[r < 0.6 * diameter_m], pts[(r > 0.6 * diameter_m) & (r < 1.2 * diameter_m)]
    if len(ring) > 50:  # remove the supporting plane (table), fitted on the ring around the object
        pl = ring - ring.mean(axis=0)
        nrm = np.linalg.svd(pl, full_matrices=False)[2][-1]
        dist = np.abs((ring - ring.mean(axis=0)) @ nrm)
        if np.median(dist) < 0.005:
            inner = inner[np.abs((inner - ring.mean(axis=0)) @ nrm) > 0.008]
    return T_objm_knt[0], inner


def object_calibration(objcal_dir, mesh_path, kinect_json, sync_json, depth_json, manual_path, out_json,
                       overlay_png, object_id: str, n_model_points: int = 3000, seed: int = 0) -> dict:
    """``T_obj_to_objm``: the marker centroid (objm origin) against the vertex centroid (obj
    origin), a rough orientation chosen among candidates by ICP, point-to-plane ICP on all the
    object-calibration frames, then an optional manual adjustment (``manual_path``, YAML with
    ``rotation_deg`` and ``translation_mm`` applied in the mesh frame)."""
    from . import meshes

    mesh = meshes.load_mesh(mesh_path)
    diameter = meshes.diameter_m(mesh.vertices)
    pts, nrm = meshes.sample_surface(mesh, n_model_points, seed=seed)
    chain = Chain(objcal_dir, kinect_json, sync_json)
    rec = kinect.open_recording(objcal_dir)
    calib = rec.calibration
    correction = _load_json(depth_json)
    views = []
    for i in range(rec.n_frames("depth")):
        T, q = object_points(rec, chain, object_id, i, calib, correction, diameter)
        if T is not None and len(q) > 50:
            views.append((T, q[:: max(1, len(q) // 1500)]))
    if len(views) < 2:
        raise CalibrationError(f"{objcal_dir}: {len(views)} usable object-calibration frames (need 2)")
    rng = np.random.default_rng(seed)
    rotations = _cube_rotations() + list(Rotation.random(72, rng=rng).as_matrix())
    coarse = views[:: max(1, len(views) // 6)]
    # the placements show the object from several sides: the centroid of all observed points (in
    # the marker frame) starts the mesh's vertex centroid better than the marker centroid does
    centre = np.concatenate([transform_points(inverse(T), q) for T, q in views]).mean(axis=0)
    T_start = make_pose(t_m=centre)
    # geometry proposes, appearance decides: near-symmetric shapes fit the depth almost equally
    # well upside down, but not the colour images
    cands = []
    for _score, T0, info0 in icp_candidates(pts, nrm, coarse, T_start, rotations, max_dist_m=0.04)[:6]:
        T, info = icp_point_to_plane(pts, nrm, views, T0, max_dist_m=0.01, n_iter=50)
        cands.append((T, info, info0))
    best_rms = min(c[1]["rms_m"] for c in cands)
    plausible = [c for c in cands if c[1]["rms_m"] <= 1.5 * best_rms]
    scored = [(_appearance_score(rec, chain, object_id, mesh, c[0]), c) for c in plausible]
    appearance, (T, info, info0) = max(scored, key=lambda x: x[0])
    manual = {"rotation_deg": [0.0, 0.0, 0.0], "translation_mm": [0.0, 0.0, 0.0]}
    if manual_path:
        import yaml

        try:
            manual.update(yaml.safe_load(Path(manual_path).read_text()) or {})
        except yaml.YAMLError as exc:
            raise CalibrationError(f"{manual_path}: not valid YAML ({exc})") from None
        T = T @ pose_from_euler(manual["rotation_deg"], mm_to_m(manual["translation_mm"]), degrees=True)
    out = {"object": object_id, "T_obj_to_objm": T.tolist(), "icp_rms_mm": float(m_to_mm(info["rms_m"])),
           "icp_matched_points": info["n_matched"], "icp_iterations": info["iterations"],
           "coarse_rms_mm": float(m_to_mm(info0["rms_m"])), "n_frames": len(views), "manual_adjustment": manual,
           "appearance_ncc": float(appearance),
           "candidates": [{"icp_rms_mm": float(m_to_mm(c[1]["rms_m"])), "appearance_ncc": float(a)} for a, c in scored]}
    _overlay(rec, chain, object_id, mesh, T, overlay_png)
    atomic.write_json(out_json, out)
    return out


def _placement_frames(rec, n_views: int = 3):
    """One colour frame from the middle of each static placement (recording pauses between them)."""
    t = rec.times_s["color"]
    gaps = np.nonzero(np.diff(t) > 0.2)[0]
    starts, stops = np.r_[0, gaps + 1], np.r_[gaps + 1, len(t)]
    return [(a + b) // 2 for a, b in zip(starts, stops)][:n_views]


def _object_renderer(object_id, mesh):
    """The process's renderer with this object's mesh uploaded (once)."""
    from .render import get_renderer

    r = get_renderer()
    key = f"capture_object_{object_id}"
    if not r.has_mesh(key):
        r.add_mesh(key, mesh)
    return r, key


def _appearance_score(rec, chain, object_id, mesh, T_obj_to_objm) -> float:
    """Mean normalised cross-correlation between the colour frames and the mesh rendered at the
    candidate calibration, inside the rendered silhouette (gain and offset invariant)."""
    r, key = _object_renderer(object_id, mesh)
    t = rec.times_s["color"]
    scores = []
    for i in _placement_frames(rec):
        T_objm_knt, ok = chain.body_to_knt(object_id, t[i:i + 1])
        if not ok[0]:
            continue
        res = r.render([(key, T_objm_knt[0] @ T_obj_to_objm)], rec.calibration.color)
        m = res.mask > 0
        if m.sum() < 50:
            continue
        a = res.rgb[m].astype(np.float64).ravel()
        b = rec.color(i)[m].astype(np.float64).ravel()
        a, b = a - a.mean(), b - b.mean()
        scores.append(float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-9)))
    return float(np.mean(scores)) if scores else -1.0


def _overlay(rec, chain, object_id, mesh, T_obj_to_objm, path, n_views: int = 3):
    """The fit by eye: the mesh contour (green) over colour frames from several placements."""
    r, key = _object_renderer(object_id, mesh)
    t = rec.times_s["color"]
    tiles = []
    for i in _placement_frames(rec, n_views):
        T_objm_knt, ok = chain.body_to_knt(object_id, t[i:i + 1])
        img = rec.color(i).copy()
        if ok[0]:
            res = r.render([(key, T_objm_knt[0] @ T_obj_to_objm)], rec.calibration.color, rgb=False)
            cnts, _ = cv2.findContours(res.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            cv2.drawContours(img, cnts, -1, (0, 255, 0), 1)
            ys, xs = np.nonzero(res.mask)
            if len(xs):
                pad = 40
                y0, y1 = max(0, ys.min() - pad), min(img.shape[0], ys.max() + pad)
                x0, x1 = max(0, xs.min() - pad), min(img.shape[1], xs.max() + pad)
                img = img[y0:y1, x0:x1]
        tiles.append(cv2.resize(img, (int(img.shape[1] * 300 / img.shape[0]), 300)))
    sheet = np.concatenate(tiles, axis=1)
    write_png(path, sheet)
