"""Vicon Nexus CSV export: writer and validating reader. docs/raw_formats.md describes the layout.

A file holds up to two blocks, each introduced by its name and the capture rate::

    Segments
    100
    ,,Kinect:Kinect,,,,,,Board:Board,,,,,
    Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ,RX,RY,RZ,TX,TY,TZ
    ,,deg,deg,deg,mm,mm,mm,deg,deg,deg,mm,mm,mm
    1200,0,12.1,...
    <blank line>
    Trajectories
    100
    ,,Kinect:K1,,,Kinect:K2,,,
    Frame,Sub Frame,X,Y,Z,X,Y,Z
    ,,mm,mm,mm,mm,mm,mm
    1200,0,...

Segment poses are ``T_subject_to_vcn`` given as Vicon helical angles (rotation vector, degrees)
and a translation in mm; marker positions are in the Vicon world frame in mm. A blank cell is a
gap (an occluded marker, an untracked segment). ``Frame`` is the Vicon's frame counter: frame
``f`` was captured at ``f / rate`` seconds on the Vicon clock.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import atomic
from .formats import read_text
from .geometry import m_to_mm, mm_to_m, pose_from_vicon_helical, vicon_helical_of

SEGMENT_COLUMNS = ("RX", "RY", "RZ", "TX", "TY", "TZ")
SEGMENT_UNITS = ("deg", "deg", "deg", "mm", "mm", "mm")
MAX_RATE_HZ = 2000.0     # Vicon cameras capture at up to 2 kHz
MAX_COORD_MM = 100000.0  # positions in the Vicon world, mm: within 100 m of its origin
MAX_ANGLE_DEG = 360.0    # helical angle components, degrees


class ViconFormatError(ValueError):
    """A Vicon CSV that cannot be used; the message names the file and the line."""


@dataclass
class ViconLog:
    """A parsed Vicon export. Poses and positions are in metres; gaps are NaN."""

    path: Path
    rate_hz: float
    frames: np.ndarray                                     # (N,) int, Vicon frame counter
    segments: dict = field(default_factory=dict)           # "Subject:Segment" -> (N, 4, 4) T_seg_to_vcn
    markers: dict = field(default_factory=dict)            # "Subject:Marker" -> (N, 3)

    @property
    def times_s(self) -> np.ndarray:
        """Capture time of each frame on the Vicon clock, seconds."""
        return self.frames / self.rate_hz

    def subjects(self) -> set:
        return {k.split(":")[0] for k in list(self.segments) + list(self.markers)}

    def segment(self, name: str) -> np.ndarray:
        """Poses of one segment; ``name`` may be ``Subject:Segment`` or the subject alone."""
        if name in self.segments:
            return self.segments[name]
        hits = [k for k in self.segments if k.split(":")[0] == name]
        if len(hits) != 1:
            raise ViconFormatError(f"{self.path}: no segment for subject {name!r} "
                                   f"(segments: {sorted(self.segments)})")
        return self.segments[hits[0]]

    def segment_at(self, name: str, query_s, max_gap_s: float | None = None, average_if_static: bool = False,
                   smooth_s: float = 0.0, order: int = 2, rot_smooth=None):
        """Poses of segment ``name`` at ``query_s`` (Vicon clock, s); see :func:`segment_at`. The
        default ``max_gap_s`` tolerates one lost frame.

        With ``average_if_static``, a body that did not move during the recording (see
        :meth:`static_pose`) gets its averaged pose at every query inside the recording: its
        per-frame marker noise, amplified by the lever arm to the scene, then drops by the square
        root of the number of frames. ``smooth_s``, ``order``: see :func:`segment_at`; the fit
        weighs each sample by the subject's markers reconstructed in it
        (:meth:`reconstructed_markers`); ``rot_smooth``: the rotation's own (half-window s,
        degree) where it differs (:func:`choose_smoothing`)."""
        gap = 2.0 / self.rate_hz if max_gap_s is None else max_gap_s
        if average_if_static:
            T = self.static_pose(name)
            if T is not None:
                q = np.atleast_1d(np.asarray(query_s, dtype=np.float64))
                inside = (q >= self.times_s[0]) & (q <= self.times_s[-1])
                out = np.full((len(q), 4, 4), np.nan)
                out[inside] = T
                return out, inside
        weights = self.reconstructed_markers(name.split(":")[0]) if smooth_s > 0 or rot_smooth else None
        return segment_at(self.times_s, self.segment(name), query_s, gap, smooth_s, order, weights, rot_smooth)

    def reconstructed_markers(self, subject: str) -> np.ndarray | None:
        """(N,) markers of ``subject`` reconstructed in each frame; None when the export has no
        trajectories for it (the segment fit's weights, :func:`smoothed_poses`)."""
        traj = [v for k, v in self.markers.items() if k.split(":")[0] == subject]
        if not traj:
            return None
        return np.sum([np.isfinite(v).all(axis=1) for v in traj], axis=0)

    def static_pose(self, name: str, tol_m: float = 0.005, tol_deg: float = 0.5):
        """The mean pose (:func:`sixdof.geometry.mean_pose`: chordal mean rotation, mean
        translation) of a segment that stayed still: 95 % of its samples within ``tol_m`` and
        ``tol_deg`` of the mean; None when it moved."""
        from .geometry import mean_pose
        from .metrics import pose_errors

        T = self.segment(name)
        T = T[np.all(np.isfinite(T.reshape(len(T), -1)), axis=1)]
        if len(T) < 10:
            return None
        out = mean_pose(T)
        dt_mm, dr_deg = pose_errors(T, out)
        if np.percentile(dt_mm, 95) > m_to_mm(tol_m) or np.percentile(dr_deg, 95) > tol_deg:
            return None
        return out

    def subject_markers(self, subject: str) -> dict:
        """``{marker name: (N, 3)}`` of one subject."""
        out = {k.split(":", 1)[1]: v for k, v in self.markers.items() if k.split(":")[0] == subject}
        if not out:
            raise ViconFormatError(f"{self.path}: no markers for subject {subject!r} "
                                   f"(subjects: {sorted(self.subjects())})")
        return out


# ------------------------------------------------------------------------------------- writer
def _fmt(x: float, digits: int) -> str:
    return "" if not np.isfinite(x) else f"{x:.{digits}f}"


def write_vicon_csv(path, rate_hz: float, frames, segments: dict | None = None, markers: dict | None = None) -> Path:
    """Write a Nexus-style export. ``segments``: name -> (N, 4, 4) poses in metres (NaN = gap);
    ``markers``: "Subject:Marker" -> (N, 3) metres (NaN = gap)."""
    frames = np.asarray(frames, dtype=np.int64)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if segments:
        names = list(segments)
        w.writerow(["Segments"])
        w.writerow([f"{rate_hz:g}"])
        w.writerow(["", ""] + sum([[n] + [""] * 5 for n in names], []))
        w.writerow(["Frame", "Sub Frame"] + list(SEGMENT_COLUMNS) * len(names))
        w.writerow(["", ""] + list(SEGMENT_UNITS) * len(names))
        cols = []
        for n in names:
            T = np.asarray(segments[n], dtype=np.float64)
            ok = np.all(np.isfinite(T.reshape(len(T), -1)), axis=1)
            hel = np.full((len(T), 3), np.nan)
            t_mm = np.full((len(T), 3), np.nan)
            if ok.any():
                hel[ok], t_mm[ok] = vicon_helical_of(T[ok])
            cols.append(np.concatenate([hel, t_mm], axis=1))
        data = np.concatenate(cols, axis=1)
        for f, row in zip(frames, data):
            w.writerow([f, 0] + [_fmt(x, 6) if j % 6 < 3 else _fmt(x, 4) for j, x in enumerate(row)])
        w.writerow([])
    if markers:
        names = list(markers)
        w.writerow(["Trajectories"])
        w.writerow([f"{rate_hz:g}"])
        w.writerow(["", ""] + sum([[n, "", ""] for n in names], []))
        w.writerow(["Frame", "Sub Frame"] + ["X", "Y", "Z"] * len(names))
        w.writerow(["", ""] + ["mm"] * 3 * len(names))
        data = np.concatenate([m_to_mm(markers[n]) for n in names], axis=1)
        for f, row in zip(frames, data):
            w.writerow([f, 0] + [_fmt(x, 4) for x in row])
    return atomic.write_text(path, buf.getvalue())


# ------------------------------------------------------------------------------------- reader
def _parse_block(path: Path, lines: list, start: int):
    """Parse one block from ``lines[start]`` (its title). Returns (title, rate, names, frames,
    values (N, C), next line index)."""
    def err(i, msg):
        return ViconFormatError(f"{path}, line {i + 1}: {msg}")

    title = lines[start][0].strip() if lines[start] else ""
    if start + 4 >= len(lines):
        raise err(start, f"block {title!r} is truncated before its data")
    try:
        rate = float(lines[start + 1][0])
    except (ValueError, IndexError):
        raise err(start + 1, "expected the capture rate (Hz)") from None
    if not 0 < rate <= MAX_RATE_HZ:
        raise err(start + 1, f"capture rate {rate} Hz, expected in (0, {MAX_RATE_HZ:g}] Hz")
    name_row, head, units = lines[start + 2], lines[start + 3], lines[start + 4]
    if head[:2] != ["Frame", "Sub Frame"]:
        raise err(start + 3, f"expected 'Frame,Sub Frame,...', got {','.join(head[:3])!r}")
    width = 6 if title == "Segments" else 3
    ncol = len(head) - 2
    if ncol <= 0 or ncol % width:
        raise err(start + 3, f"{ncol} value columns is not a multiple of {width}")
    names = [name_row[2 + k * width].strip() if 2 + k * width < len(name_row) else "" for k in range(ncol // width)]
    for k, n in enumerate(names):
        if ":" not in n:
            raise err(start + 2, f"column group {k + 1} has name {n!r}, expected 'Subject:Name'")
    want_units = list(SEGMENT_UNITS) * len(names) if width == 6 else ["mm"] * ncol
    if [u.strip() for u in units[2:2 + ncol]] != want_units:
        raise err(start + 4, f"units must be {','.join(want_units[:width])} per group (millimetres, degrees)")
    frames, rows = [], []
    i = start + 5
    while i < len(lines) and lines[i] and any(c.strip() for c in lines[i]):
        row = lines[i]
        if len(row) != ncol + 2:
            raise err(i, f"{len(row)} cells, expected {ncol + 2} (truncated or malformed row)")
        try:
            frames.append(int(row[0]))
        except ValueError:
            raise err(i, f"frame number {row[0]!r} is not an integer") from None
        vals = []
        for col, c in enumerate(row[2:], start=3):
            try:
                v = float(c) if c.strip() else np.nan
            except ValueError:
                raise err(i, f"column {col}: non-numeric cell {c!r}") from None
            bound = MAX_ANGLE_DEG if width == 6 and (col - 3) % 6 < 3 else MAX_COORD_MM
            if c.strip() and not abs(v) <= bound:  # also catches inf and nan written as text
                raise err(i, f"column {col}: {c!r} is not a finite value within +-{bound:g} "
                             f"({'deg' if bound == MAX_ANGLE_DEG else 'mm'}; a gap is a blank cell)")
            vals.append(v)
        rows.append(vals)
        i += 1
    if not frames:
        raise err(start + 5, f"block {title!r} has no data rows")
    frames = np.array(frames, dtype=np.int64)
    bad = np.nonzero(np.diff(frames) <= 0)[0]
    if len(bad):
        raise err(start + 5 + bad[0] + 1, f"frame numbers are not increasing ({frames[bad[0]]} then {frames[bad[0] + 1]})")
    while i < len(lines) and (not lines[i] or not any(c.strip() for c in lines[i])):
        i += 1
    return title, rate, names, frames, np.array(rows, dtype=np.float64), i


def read_vicon_csv(path, require_subjects=()) -> ViconLog:
    """Read and validate a Nexus-style export; ``require_subjects`` must all be present."""
    path = Path(path)
    text = read_text(path, ViconFormatError, "Vicon CSV")
    try:
        lines = list(csv.reader(io.StringIO(text)))
    except csv.Error as exc:
        raise ViconFormatError(f"{path}: not a readable CSV ({exc})") from None
    if text and not text.endswith("\n") and lines and any(c.strip() for c in lines[-1]):
        raise ViconFormatError(f"{path}, line {len(lines)}: the file is truncated inside this row (no final newline): "
                               f"the last value may be cut short")
    log, i = None, 0
    while i < len(lines):
        if not lines[i] or not any(c.strip() for c in lines[i]):
            i += 1
            continue
        title = lines[i][0].strip()
        if title not in ("Segments", "Trajectories"):
            raise ViconFormatError(f"{path}, line {i + 1}: expected a 'Segments' or 'Trajectories' block, got {title!r}")
        title, rate, names, frames, values, i = _parse_block(path, lines, i)
        if log is None:
            log = ViconLog(path, rate, frames)
        elif rate != log.rate_hz or not np.array_equal(frames, log.frames):
            raise ViconFormatError(f"{path}: block {title!r} has other frames or rate than the first block")
        if title == "Segments":
            for k, n in enumerate(names):
                v = values[:, 6 * k:6 * k + 6]
                T = np.full((len(frames), 4, 4), np.nan)
                ok = np.all(np.isfinite(v), axis=1)
                if ok.any():
                    T[ok] = pose_from_vicon_helical(v[ok, :3], v[ok, 3:])
                log.segments[n] = T
        else:
            for k, n in enumerate(names):
                log.markers[n] = mm_to_m(values[:, 3 * k:3 * k + 3])
    if log is None:
        raise ViconFormatError(f"{path}: empty file")
    missing = [s for s in require_subjects if s not in log.subjects()]
    if missing:
        raise ViconFormatError(f"{path}: subject(s) {missing} missing (present: {sorted(log.subjects())})")
    return log


def segment_at(times_s, poses, query_s, max_gap_s: float, smooth_s: float = 0.0, order: int = 2, weights=None,
               rot_smooth=None):
    r"""Segment poses at arbitrary times from samples with gaps (NaN poses).

    Interpolates (SLERP + linear, :func:`sixdof.geometry.interpolate_poses`) between the two valid
    samples that bracket each query. A query is invalid, and gets NaN, when it lies outside the
    valid samples or its bracketing samples are more than ``max_gap_s`` apart: gaps are flagged,
    never bridged. Returns ``(poses (Q, 4, 4), valid (Q,))``.

    With ``smooth_s`` > 0 a valid query instead takes a local polynomial fit (degree ``order``,
    weighted least squares, a Savitzky-Golay filter evaluated at the query time) to the valid
    samples within ``smooth_s`` of it: translation per axis, rotation as the rotation vectors
    :math:`\log(R_{ref}^T R_k)` about the sample nearest the query, :math:`R = R_{ref}
    \exp(w(q))`. ``weights`` (N,), per sample: the inverse variance of its pose up to a
    constant; for a rigid fit to :math:`m` markers with independent noise the variance of the
    pose goes as :math:`1/m`, so the Vicon weights are the markers reconstructed
    (:meth:`ViconLog.reconstructed_markers`). None weighs all samples alike (:func:`smoothed_poses`).
    ``rot_smooth`` = (half-window s, degree): the rotation's own fit, where it differs from the
    translation's (:func:`choose_smoothing`); None: the same."""
    from .geometry import interpolate_poses

    times_s = np.asarray(times_s, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.float64)
    q = np.atleast_1d(np.asarray(query_s, dtype=np.float64))
    ok = np.all(np.isfinite(poses.reshape(len(poses), -1)), axis=1)
    t, P = times_s[ok], poses[ok]
    w = None if weights is None else np.asarray(weights, dtype=np.float64)[ok]
    out = np.full((len(q), 4, 4), np.nan)
    if len(t) < 2:
        return out, np.zeros(len(q), bool)
    j = np.searchsorted(t, q, side="right")
    inside = (j > 0) & (j < len(t)) | (q == t[-1])
    j = np.clip(j, 1, len(t) - 1)
    gap = t[j] - t[j - 1]
    valid = inside & (gap <= max_gap_s + 1e-9)
    if valid.any():
        out[valid] = (smoothed_poses(t, P, q[valid], smooth_s, order, w) if smooth_s > 0
                      else interpolate_poses(t, P, q[valid]))
        if rot_smooth is not None and tuple(rot_smooth) != (smooth_s, order):
            hw_r, order_r = rot_smooth
            out[valid, :3, :3] = (smoothed_poses(t, P, q[valid], hw_r, order_r, w) if hw_r > 0
                                  else interpolate_poses(t, P, q[valid]))[:, :3, :3]
    return out, valid


def smoothed_poses(times_s, poses, query_s, half_window_s: float, order: int = 2, weights=None) -> np.ndarray:
    """(Q, 4, 4): at each query, the degree-``order`` weighted least-squares polynomial through
    the poses sampled within ``half_window_s`` of it, evaluated at the query (see
    :func:`segment_at`; ``weights`` (N,) > 0, None: uniform); falls back to interpolation where
    fewer than ``order + 2`` samples lie in the window."""
    from scipy.spatial.transform import Rotation

    from .geometry import interpolate_poses, make_pose

    t = np.asarray(times_s, dtype=np.float64)
    sw_all = np.ones(len(t)) if weights is None else np.sqrt(np.asarray(weights, dtype=np.float64))
    out = np.empty((len(query_s), 4, 4))
    for n, q in enumerate(np.asarray(query_s, dtype=np.float64)):
        lo, hi = np.searchsorted(t, q - half_window_s - 1e-9), np.searchsorted(t, q + half_window_s + 1e-9)
        if hi - lo < order + 2:
            out[n] = interpolate_poses(t, poses, np.array([q]))[0]
            continue
        dt = t[lo:hi] - q
        sw = sw_all[lo:hi, None]
        A = np.vander(dt, order + 1, increasing=True)                       # columns 1, dt, dt^2, ...
        k = lo + int(np.argmin(np.abs(dt)))
        R_ref = Rotation.from_matrix(poses[k, :3, :3])
        w = (R_ref.inv() * Rotation.from_matrix(poses[lo:hi, :3, :3])).as_rotvec()
        coef, *_ = np.linalg.lstsq(A * sw, np.column_stack([poses[lo:hi, :3, 3], w]) * sw, rcond=None)
        out[n] = make_pose((R_ref * Rotation.from_rotvec(coef[0, 3:])).as_matrix(), coef[0, :3])
    return out


def loo_residuals(times_s, poses, half_window_s: float, order: int, weights=None, span_s=None):
    r"""How well the local fit of :func:`smoothed_poses` (half-window ``half_window_s``, degree
    ``order``, ``weights`` as there) predicts a Vicon sample it is not given: the weighted mean
    squared leave-one-out residuals ``(translation m^2, rotation rad^2)`` over the valid samples
    inside ``span_s`` = (first, last) (all of them when None) whose window holds at least
    ``order + 3`` samples, and their count.

    At sample :math:`k` the fit is the weighted least squares of :func:`smoothed_poses` about
    :math:`R_{ref} = R_k`, evaluated at :math:`t_k`; with its residual :math:`e_k` (the sample
    minus the fit) and its leverage :math:`h_k = w_k [(A^T W A)^{-1}]_{00}` (the weight the fit
    gives the sample itself), the residual of the fit without the sample is exactly
    :math:`e_k / (1 - h_k)`, the identity of linear least squares, so no refit is needed. Its
    mean square is the sample's noise plus the fit's own error there (lag and noise), and the
    noise does not depend on the fit: the smallest score marks the best window and degree
    (cross-validation, :func:`choose_smoothing`)."""
    from scipy.spatial.transform import Rotation

    t = np.asarray(times_s, dtype=np.float64)
    P = np.asarray(poses, dtype=np.float64)
    ok = np.all(np.isfinite(P.reshape(len(P), -1)), axis=1)
    w_all = np.ones(len(t)) if weights is None else np.asarray(weights, dtype=np.float64)
    t, P, w_all = t[ok], P[ok], w_all[ok]
    R_all = Rotation.from_matrix(P[:, :3, :3])                  # once, not once per window
    lo_t, hi_t = (t[0], t[-1]) if span_s is None else span_s
    sq_t, sq_r, ws = [], [], []
    for k in np.nonzero((t >= lo_t) & (t <= hi_t))[0]:
        lo = np.searchsorted(t, t[k] - half_window_s - 1e-9)
        hi = np.searchsorted(t, t[k] + half_window_s + 1e-9)
        if hi - lo < order + 3:
            continue
        dt = t[lo:hi] - t[k]
        w = w_all[lo:hi]
        A = np.vander(dt, order + 1, increasing=True)
        rot = (R_all[k].inv() * R_all[lo:hi]).as_rotvec()
        y = np.column_stack([P[lo:hi, :3, 3], rot])
        sw = np.sqrt(w)[:, None]
        coef, *_ = np.linalg.lstsq(A * sw, y * sw, rcond=None)
        h = w_all[k] * np.linalg.pinv((A * w[:, None]).T @ A)[0, 0]
        if not h < 1.0 - 1e-9:
            continue
        e = (y[k - lo] - coef[0]) / (1.0 - h)
        sq_t.append(e[:3] @ e[:3])
        sq_r.append(e[3:] @ e[3:])
        ws.append(w_all[k])
    if not ws:
        return np.inf, np.inf, 0
    ws = np.asarray(ws)
    return float(np.dot(ws, sq_t) / ws.sum()), float(np.dot(ws, sq_r) / ws.sum()), len(ws)


def choose_smoothing(times_s, poses, candidates, weights=None, span_s=None) -> dict:
    """The local fit's half-window and degree, chosen apart for the translation and the rotation
    from ``candidates`` ((half-window s, degree), ...) by the smallest leave-one-out score of
    :func:`loo_residuals` over ``span_s`` (cross-validation: it reads the Vicon samples alone,
    never a truth). Returns ``{"translation": (s, degree), "rotation": (s, degree), "scores":
    [(s, degree, translation m^2, rotation rad^2, samples), ...]}``; the first candidate wins
    where none can be scored."""
    scores = [(float(hw), int(o), *loo_residuals(times_s, poses, hw, o, weights, span_s)) for hw, o in candidates]
    if not scores:
        raise ValueError("choose_smoothing: no candidate window")
    best_t = min(scores, key=lambda s: s[2])
    best_r = min(scores, key=lambda s: s[3])
    return {"translation": best_t[:2], "rotation": best_r[:2], "scores": scores}

