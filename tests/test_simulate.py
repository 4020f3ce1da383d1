"""The rig simulator: its raw logs read back with the parsers the calibration stages use, its
noise and artefact models are present, and bad raw input gets clear errors."""
import json
import shutil

import numpy as np
import pytest
import trimesh

from conftest import simulator_config
from sixdof import geometry as g
from sixdof import kinect, meshes, plan, simulate, vicon
from sixdof.camera import Intrinsics

CFG = simulator_config((320, 180), pivot_s=2.0)


@pytest.fixture(scope="module")
def sim(tmp_path_factory, data_dir):
    root = tmp_path_factory.mktemp("sim")
    mesh = {"lego": meshes.load_mesh(data_dir / "objects/lego/model.ply")}
    for name in ("lego-interaction_hard", "lego-stability_near_1", "calib_pivot_0"):
        simulate.simulate_session(name, root / "raw" / name, root / "truth" / name, root / f"{name}.png", 7, CFG, mesh)
    return root


def test_raw_logs_read_back(sim):
    d = sim / "raw" / "lego-interaction_hard"
    log = vicon.read_vicon_csv(d / "vicon.csv", require_subjects=["Kinect", "lego"])
    assert log.rate_hz == 100 and len(log.frames) > 60
    assert set(log.subject_markers("lego")) == {f"M{k}" for k in range(1, 8)}
    rec = kinect.open_recording(d)
    assert rec.n_frames("color") == rec.n_frames("depth") == 18
    assert rec.color(0).shape == (180, 320, 3) and rec.depth_mm(0).dtype == np.uint16
    assert rec.calibration.depth == simulate.DEPTH
    assert rec.calibration.color == Intrinsics(1081.37, 1081.37, 959.5, 539.5, 1920, 1080).resized(320, 180)
    assert np.all(np.diff(rec.times_s["color"]) > 0.02)
    info = json.loads((d / "session.json").read_text())
    assert info["scenario"] == "interaction" and info["object"] == "lego"
    assert (sim / "lego-interaction_hard.png").stat().st_size > 1000   # contact sheet
    pivot = vicon.read_vicon_csv(sim / "raw/calib_pivot_0/vicon.csv", require_subjects=["Board", "Probe"])
    assert not (sim / "raw/calib_pivot_0/kinect").exists()
    tip = pivot.markers["Probe:Tip"]
    ok = np.isfinite(tip).all(axis=1)
    truth = json.loads((sim / "truth/calib_pivot_0/truth.json").read_text())
    # the probe marker stays on a 15 cm sphere around the corner
    T_brd = pivot.segment("Board")[ok][0]
    corner = g.transform_points(T_brd, np.array(truth["corners_brd_m"])[[0]])[0]
    r = np.linalg.norm(tip[ok] - corner, axis=1)
    assert abs(np.median(r) - simulate.PROBE_LENGTH_M) < 0.002


def test_marker_gaps_are_gaps(sim):
    log = vicon.read_vicon_csv(sim / "raw/lego-interaction_hard/vicon.csv")
    m = np.stack(list(log.subject_markers("lego").values()))
    # random dropouts plus the markers the two hands of the free-hard grip hide from the cameras
    assert np.isnan(m).any() and np.isfinite(m).mean() > 0.5


def test_time_offset_is_applied(sim):
    """The Vicon chain reproduces the true pose at t_kinect + delta, and not at t_kinect."""
    d = sim / "raw" / "lego-interaction_hard"
    truth = json.loads((sim / "truth/lego-interaction_hard/truth.json").read_text())
    frames = np.load(sim / "truth/lego-interaction_hard/frames.npz")
    log = vicon.read_vicon_csv(d / "vicon.csv")
    t_k = kinect.open_recording(d).times_s["color"]
    delta = truth["delta_s"]
    assert abs(delta) > 0.005

    def chain_error(shift):
        err = []
        seg_k, seg_o = log.segment("Kinect"), log.segment("lego")
        ok = np.isfinite(seg_k[:, 0, 0]) & np.isfinite(seg_o[:, 0, 0])
        t_v = log.times_s[ok]
        Tk = g.interpolate_poses(t_v, seg_k[ok], t_k + shift)
        To = g.interpolate_poses(t_v, seg_o[ok], t_k + shift)
        T = g.inverse(np.array(truth["T_knt_to_kntm"])) @ g.inverse(Tk) @ To @ np.array(truth["T_obj_to_objm"])
        err = np.linalg.norm(T[:, :3, 3] - frames["T_obj_to_knt"][:, :3, 3], axis=1)
        return np.median(err)

    assert chain_error(delta) < 0.003          # within Vicon noise and timestamp jitter
    assert chain_error(0.0) > 3 * chain_error(delta)


def test_marker_patches_are_badly_wrong(sim):
    p = np.load(sim / "truth/lego-stability_near_1/frames.npz")["marker_patches"]
    assert len(p) > 100
    clean, raw = p[:, 4].astype(float), p[:, 5].astype(float)
    both = (clean > 0) & (raw > 0)
    rmse = np.sqrt(np.mean((raw[both] - clean[both]) ** 2))
    assert rmse > 50.0                         # mm; the paper measured 139.8 mm
    assert (raw[clean > 0] == 0).mean() > 0.1  # and holes


def test_depth_noise_grows_with_distance():
    rig = simulate.make_rig(3, (320, 180))
    sensor = simulate.DepthSensor(rig)
    rng = np.random.default_rng(0)
    stds = []
    for z in (0.8, 2.0):
        plane = np.full(rig.calib.depth.shape, z, np.float32)
        d_mm, _ = sensor.measure(plane, np.zeros((0, 3)), 0.0015, rng)
        expected = g.m_to_mm(rig.depth_scale * z + rig.depth_offset_m)
        centre = d_mm[150:270, 180:330].astype(float)
        centre = centre[centre > 0]
        stds.append(np.std(centre - expected))
        assert abs(np.mean(centre) - expected) < 1.0   # the bias is the model's, unbiased noise
    assert stds[1] > 2.5 * stds[0]


def test_depth_bias_is_present():
    rig = simulate.make_rig(3, (320, 180))
    assert rig.depth_scale != 1.0 and rig.depth_offset_m != 0.0


def test_vicon_static_noise_level(sim):
    log = vicon.read_vicon_csv(sim / "raw/lego-stability_near_1/vicon.csv")
    m = np.stack(list(log.subject_markers("Kinect").values()))  # (markers, N, 3), static
    std_mm = np.nanstd(m, axis=1).mean() * 1000
    assert 0.04 < std_mm < 0.2  # 0.15 mm per marker, ~0.09 mm per axis


# ----------------------------------------------------------------------- bad raw input
def copy_session(sim, tmp_path, name="lego-stability_near_1"):
    dst = tmp_path / name
    shutil.copytree(sim / "raw" / name, dst)
    return dst


def test_truncated_vicon_csv(sim, tmp_path):
    d = copy_session(sim, tmp_path)
    text = (d / "vicon.csv").read_text()
    (d / "vicon.csv").write_text(text[: len(text) // 3])
    with pytest.raises(vicon.ViconFormatError, match="vicon.csv.*(truncated|cells)"):
        vicon.read_vicon_csv(d / "vicon.csv")


def test_non_monotonic_timestamps(sim, tmp_path):
    d = copy_session(sim, tmp_path)
    lines = (d / "kinect/timestamps.csv").read_text().splitlines()
    lines[2], lines[3] = lines[3], lines[2]
    (d / "kinect/timestamps.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(kinect.KinectFormatError, match="timestamps.csv"):
        kinect.open_recording(d)


def test_non_monotonic_vicon_frames(sim, tmp_path):
    d = copy_session(sim, tmp_path)
    lines = (d / "vicon.csv").read_text().splitlines()
    lines[6], lines[7] = lines[7], lines[6]
    (d / "vicon.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(vicon.ViconFormatError, match="not increasing"):
        vicon.read_vicon_csv(d / "vicon.csv")


def test_missing_subject(sim):
    with pytest.raises(vicon.ViconFormatError, match=r"subject\(s\) \['dragon'\] missing"):
        vicon.read_vicon_csv(sim / "raw/lego-stability_near_1/vicon.csv", require_subjects=["Kinect", "dragon"])


def test_unreadable_png(sim, tmp_path):
    d = copy_session(sim, tmp_path)
    (d / "kinect/depth/000002.png").write_bytes(b"\x89PNG\r\n\x1a\nbroken")
    rec = kinect.open_recording(d)
    with pytest.raises(kinect.KinectFormatError, match="000002.png"):
        rec.depth_mm(2)
    (d / "kinect/color/000001.png").unlink()
    with pytest.raises(kinect.KinectFormatError, match="1 frames present|frames present"):
        kinect.open_recording(d)


def test_deterministic_from_seed(tmp_path, data_dir):
    mesh = {"lego": meshes.load_mesh(data_dir / "objects/lego/model.ply")}
    cfg = {**CFG, "durations_s": {**CFG["durations_s"], "occlusion": 0.1}}
    outs = []
    for run in ("a", "b"):
        simulate.simulate_session("lego-occlusion_v_30", tmp_path / run / "raw", tmp_path / run / "truth",
                                  tmp_path / run / "c.png", 11, cfg, mesh)
        outs.append(tmp_path / run)
    for rel in ("raw/vicon.csv", "raw/kinect/timestamps.csv", "raw/kinect/color/000001.png",
                "raw/kinect/depth/000001.png", "truth/truth.json"):
        assert (outs[0] / rel).read_bytes() == (outs[1] / rel).read_bytes(), rel
    simulate.simulate_session("lego-occlusion_v_30", tmp_path / "c" / "raw", tmp_path / "c" / "truth",
                              tmp_path / "c" / "c.png", 12, cfg, mesh)
    assert (tmp_path / "c/raw/vicon.csv").read_bytes() != (outs[0] / "raw/vicon.csv").read_bytes()


def test_a_batch_of_sessions_writes_what_each_session_alone_writes(sim, tmp_path, data_dir):
    """The simulator's batch job (one process, one renderer for several sessions) writes the
    same bytes as the sessions simulated one at a time, in any order: run here in the order
    opposite to the fixture's, so that nothing one session leaves in the renderer reaches the next."""
    names = ["calib_pivot_0", "lego-stability_near_1", "lego-interaction_hard"]
    out = tmp_path / "batch"
    # the mesh as Snakemake passes one input file: a path alone, not a list
    summaries = simulate.run_sessions_job(names, data_dir / "objects/lego/model.ply", [out / "raw" / n for n in names],
                                          [out / "truth" / n for n in names], [out / f"{n}.png" for n in names], 7, CFG)
    assert len(summaries) == 3
    for n in names:
        for kind in ("raw", "truth"):
            files = sorted(p.relative_to(sim / kind / n) for p in (sim / kind / n).rglob("*") if p.is_file())
            assert files and files == sorted(p.relative_to(out / kind / n) for p in (out / kind / n).rglob("*") if p.is_file())
            for rel in files:
                assert (out / kind / n / rel).read_bytes() == (sim / kind / n / rel).read_bytes(), (n, kind, rel)
        assert (out / f"{n}.png").read_bytes() == (sim / f"{n}.png").read_bytes()
    with pytest.raises(ValueError, match="2 sessions but 1 raw"):
        simulate.run_sessions_job(names[:2], [], [out / "x"], [out / "y", out / "z"], [out / "a", out / "b"], 7, CFG)


def test_only_reports_read_the_truth():
    """The hidden truth is written by the simulator and may be read by accuracy reports only."""
    from conftest import ROOT

    for smk in (ROOT / "rules").glob("*.smk"):
        if "resources/truth" in smk.read_text():
            assert smk.name in ("simulate.smk", "accuracy.smk") or "report" in smk.name, smk.name


def test_session_names():
    names = plan.session_names(["lego"], ["stability_near_1", "interaction_hard"])
    assert names == ["calib_pivot_0", "calib_pivot_1", "calib_pivot_2", "calib_pivot_3", "calib_checkerboard",
                     "calib_depth_target", "calib_background", "lego-objcal", "lego-stability_near_1",
                     "lego-interaction_hard"]
    assert plan.parse_session("calib_background") == {"kind": "background"}
    assert plan.parse_session("lego-occlusion_h_45")["params"]["occlusion_percent"] == 45
    with pytest.raises(ValueError):
        plan.parse_session("lego-occlusion_h_50")


# ------------------------------------------------------------- scene, hand motion, sensor effects
def _plane_depth(sensor, normal_cam, point_cam):
    """True z-depth (m) of an infinite plane through ``point_cam`` with ``normal_cam``, seen by the
    depth camera: along the ray r = (x, y, 1), s = n.p / n.r and z = s."""
    n = np.asarray(normal_cam, float) / np.linalg.norm(normal_cam)
    s = (n @ np.asarray(point_cam, float)) / (sensor.rays @ n)
    return np.where(s > 0, s, 0.0).astype(np.float32)


@pytest.mark.parametrize("tilt_deg", [0.0, 20.0, 35.0])
def test_a_flat_wall_has_no_holes_beyond_the_sensor_model(tilt_deg):
    """A plane at 0.7-4.3 m, tilted up to 35 degrees, comes back complete where the ray meets it
    under the grazing-angle onset (72 degrees): no flying pixels, no dropouts, no marker
    artefacts. Beyond the onset the model drops pixels, as it says."""
    rig = simulate.make_rig(3, (320, 180))
    sensor = simulate.DepthSensor(rig)
    t = np.deg2rad(tilt_deg)
    n = np.array([np.sin(t), 0.0, -np.cos(t)])
    z = _plane_depth(sensor, n, [0.0, 0.0, 1.2])
    measured = rig.depth_scale * z + rig.depth_offset_m
    incidence = np.rad2deg(np.arccos(np.abs(sensor.rays @ n) / np.linalg.norm(sensor.rays, axis=-1)))
    d_mm, patches = sensor.measure(z, np.zeros((0, 3)), 0.0015, np.random.default_rng(1))
    inside = (measured > 0.55) & (measured < 4.3) & (incidence < rig.sensor["grazing_start_deg"] - 0.5)
    assert inside.mean() > 0.8 and patches == []
    assert (d_mm[inside] == 0).sum() == 0


def test_the_sensor_range_is_the_only_cut_on_a_wall():
    """The triangular holes of the old contact sheets: two walls meeting at an edge, beyond the
    Kinect V2's 4.5 m. Exactly the pixels whose true depth is out of [0.5, 4.5] m are missing."""
    rig = simulate.make_rig(3, (320, 180))
    sensor = simulate.DepthSensor(rig)
    z = _plane_depth(sensor, [0.5, 0.0, -1.0], [0.0, 0.0, 4.2])   # a wall running out of range
    d_mm, _ = sensor.measure(z, np.zeros((0, 3)), 0.0015, np.random.default_rng(1))
    measured = rig.depth_scale * z + rig.depth_offset_m
    out = (measured < 0.5) | (measured > 4.5)
    assert 0.1 < out.mean() < 0.9
    # the noise (sigma 25 mm at 4.5 m) may push a pixel near the limit across it: compare 5
    # sigma away from it
    clear = np.abs(measured - 4.5) > 0.125
    assert np.array_equal((d_mm == 0)[clear], out[clear])


def test_moving_edges_drop_or_mix_depth():
    rig = simulate.make_rig(3, (320, 180))
    sensor = simulate.DepthSensor(rig)
    wall = np.full(rig.calib.depth.shape, 2.0, np.float32)
    a, b = wall.copy(), wall.copy()
    a[:, 100:200] = 1.0              # a box in front, 20 px further right at the end
    b[:, 120:220] = 1.0
    d_static, _ = sensor.measure(a, np.zeros((0, 3)), 0.0015, np.random.default_rng(2))
    d_moving, _ = sensor.measure(a, np.zeros((0, 3)), 0.0015, np.random.default_rng(2), z_span=(a, b))
    band = np.zeros(a.shape, bool)
    band[:, 100:120] = band[:, 200:220] = True
    far = (slice(None), slice(0, 95))
    assert np.array_equal(d_static[far], d_moving[far])       # untouched away from the edges
    lost = (d_moving[band] == 0).mean()
    mixed = d_moving[band][d_moving[band] > 0]
    assert 0.4 < lost < 0.8                                     # motion_edge_invalid = 0.6
    assert ((mixed > 1000 + 30) & (mixed < 2000)).mean() > 0.8  # between the two surfaces


def test_hand_hides_markers_from_the_vicon():
    caps = [(np.array([0.0, 0.0, 0.0]), np.array([0.01, 0.0, 0.0]), 0.02, "skin")]
    T_hand = np.tile(np.eye(4), (1, 1, 1))
    markers = np.array([[[0.0, 0.0, 1.0], [0.005, 0.0, 0.0], [0.0, 0.5, 1.0]]])   # free, under the hand, facing down
    normals = np.array([[[0, 0, 1.0], [0, 0, 1.0], [0, 0, -1.0]]])
    seen = simulate.marker_seen(markers, normals, T_hand, caps)
    assert seen.tolist() == [[True, False, False]]
    # a sphere on the line of sight to one camera hides the marker from that camera only
    cam = simulate.vicon_cameras()[0]
    c = markers[0, 0] + 0.1 * (cam - markers[0, 0]) / np.linalg.norm(cam - markers[0, 0])
    caps = [(c, c, 0.03, "skin")]
    seen = simulate.marker_seen(markers[:, :1], normals[:, :1], T_hand, caps, min_cameras=8)
    assert not seen[0, 0] and simulate.marker_seen(markers[:, :1], normals[:, :1], T_hand, caps, min_cameras=2)[0, 0]


@pytest.mark.parametrize("motion", ["translation", "rotation", "full", "hard"])
def test_hand_motions_reach_their_peak_speeds(motion, data_dir):
    """The oscillations are scaled to the speeds of ``INTERACTION_MOTIONS``, checked here by
    finite differences of the posed object (an independent path from the scaling)."""
    mesh = meshes.load_mesh(data_dir / "objects/lego/model.ply")
    spec = plan.parse_session(f"lego-interaction_{motion}")
    rig = simulate.make_rig(3, (320, 180))
    body = simulate.make_object_body("lego", mesh, 3)
    m = simulate.SessionMotion(spec, rig, body, np.random.default_rng(4), {"interaction": 1.5})
    t = np.linspace(0, 2.5, 5001)
    P = m.poses(t)["obj"]
    v = np.linalg.norm(np.diff(P[:, :3, 3], axis=0), axis=1) / (t[1] - t[0])
    w = np.rad2deg(g.rotvec_of(np.swapaxes(P[:-1, :3, :3], 1, 2) @ P[1:, :3, :3]))
    w = np.linalg.norm(w, axis=1) / (t[1] - t[0])
    prof = simulate.INTERACTION_MOTIONS[motion]
    assert abs(v.max() - prof["v_mps"]) < 0.02 * prof["v_mps"]
    assert abs(w.max() - prof["w_dps"]) < 0.02 * prof["w_dps"]
    assert np.abs(np.diff(v)).max() / (t[1] - t[0]) < 40.0     # under 4 g: a hand, smooth


def test_the_object_sits_off_the_turntables_axis(data_dir):
    """A hand-placed object's origin is off the turntable's axis, so it moves on a circle of that
    radius as the turntable turns (checked on the posed object, apart from the offset's code);
    an object whose centre of mass the offset would put off the turntable is moved in until it
    rests on it."""
    mesh = meshes.load_mesh(data_dir / "objects/lego/model.ply")
    spec = plan.parse_session("lego-occlusion_h_30")
    rig = simulate.make_rig(3, (320, 180))
    body = simulate.make_object_body("lego", mesh, 3)
    m = simulate.SessionMotion(spec, rig, body, np.random.default_rng(4),
                               {"occlusion": 2.0, "turntable_deg_s": 40.0, "turntable_offset_mm": [20.0, 40.0]})
    t = np.linspace(0, 9.0, 901)  # a full turn at 40 deg/s
    P = m.poses(t)
    axis_xy = P["turntable"][0, :2, 3]
    r = np.linalg.norm(P["obj"][:, :2, 3] - axis_xy, axis=1)
    assert 0.02 <= r.min() and r.max() <= 0.04 and np.ptp(r) < 1e-9   # a circle about the axis
    assert np.ptp(P["obj"][:, 0, 3]) > 2 * r[0] * 0.99                  # which it goes round
    rng = np.random.default_rng(0)
    # a disc wider than the turntable keeps its offset (it overhangs the rim, resting on it)
    big = trimesh.creation.cylinder(radius=0.25, height=0.05, sections=64)
    assert 0.03 <= np.linalg.norm(simulate.turntable_offset(big, np.eye(3), rng, (0.03, 0.04))) <= 0.04
    # one whose centre of mass would leave the turntable is moved in until it rests on it
    off = big.copy()
    off.apply_translation([0.185, 0.0, 0.0])  # its centroid 5 mm inside the limit of 0.19 m
    for _ in range(20):
        o = simulate.turntable_offset(off, np.eye(3), rng, (0.03, 0.04))
        assert np.linalg.norm(off.centroid[:2] + o) <= 0.19 + 1e-12
    assert 0 < np.linalg.norm(o) <= 0.04
    with pytest.raises(ValueError, match="turntable_offset_mm"):
        simulate.turntable_offset(mesh, np.eye(3), rng, (0.04, 0.02))


def test_occluder_edge_known_answers():
    """The panel's edge at pct % of the points' extent across it, in x/z (from the left) or in y/z
    (from the bottom, +y down); bad arguments are refused."""
    pts = np.array([[-0.1, -0.05, 1.0], [0.1, 0.05, 1.0], [0.3, 0.25, 2.0]])  # x/z in [-0.1, 0.15], y/z in [-0.05, 0.125]
    assert simulate.occluder_edge(pts, 0, "h") == pytest.approx(-0.1)
    assert simulate.occluder_edge(pts, 40, "h") == pytest.approx(-0.1 + 0.4 * 0.25)
    assert simulate.occluder_edge(pts, 100, "h") == pytest.approx(0.15)
    assert simulate.occluder_edge(pts, 0, "v") == pytest.approx(0.125)
    assert simulate.occluder_edge(pts, 75, "v") == pytest.approx(0.125 - 0.75 * 0.175)
    for args in ((pts, 30, "d"), (pts, 120, "h"), (pts * [1, 1, -1], 30, "h"), (np.zeros((0, 3)), 30, "v")):
        with pytest.raises(ValueError):
            simulate.occluder_edge(*args)


def test_hidden_share_counts_what_lies_in_front():
    obj = np.zeros((4, 4))
    obj[1:3, 1:3] = 1.0                        # the object: 4 pixels at 1 m
    scene = np.where(obj > 0, obj, 2.0)
    scene[1, 1] = 0.6                          # one hidden by something in front
    scene[1, 2] = 0.998                        # within the tolerance: the object itself
    scene[2, 2] = 0.0                          # no depth there: not counted as hidden
    assert simulate.hidden_share(obj, scene) == pytest.approx(0.25)
    assert np.isnan(simulate.hidden_share(np.zeros((4, 4)), scene))


@pytest.mark.parametrize("orientation", ["h", "v"])
def test_the_panel_hides_its_percentage_of_the_object(orientation, data_dir):
    """The occlusion scenario's panel, as posed in the scene, covers the nominal percentage of the
    object's extent across its edge, over the whole recording. Checked apart from the edge's own
    formula: each object point's line of sight is intersected with the panel's rectangle (its
    world pose and size), and the covered points' extent is compared with the percentage."""
    mesh = meshes.load_mesh(data_dir / "objects/lego/model.ply")
    rig = simulate.make_rig(3, (320, 180))
    body = simulate.make_object_body("lego", mesh, 3)
    pw, ph = simulate.scene.PANEL_SIZE_M
    covered_share = []
    for pct in (15, 45, 75):
        spec = plan.parse_session(f"lego-occlusion_{orientation}_{pct}")
        m = simulate.SessionMotion(spec, rig, body, np.random.default_rng(pct),
                                   {"occlusion": 1.0, "turntable_deg_s": 40.0, "turntable_offset_mm": [20.0, 40.0]})
        t = np.linspace(0.0, 1.0, 11)
        P = m.poses(t)
        T_w2c = g.inverse(P["knt"][0])
        T_c2pan = g.inverse(T_w2c @ P["panel"][0])
        pts = np.concatenate([g.transform_points(T_w2c @ P["obj"][i], mesh.vertices[::7]) for i in range(len(t))])
        # the line of sight s * p (s in (0, 1)) meets the panel's plane (z_pan = 0 in its frame)
        o, d = T_c2pan[:3, 3], T_c2pan[:3, :3] @ pts.T
        s = -o[2] / d[2]
        hit = o[None] + (s[:, None] * d.T)
        covered = (s > 0) & (s < 1) & (np.abs(hit[:, 0]) <= pw / 2) & (np.abs(hit[:, 1]) <= ph / 2)
        u = pts[:, 0 if orientation == "h" else 1] / pts[:, 2]
        share = (u[covered].max() - u.min()) / np.ptp(u) if orientation == "h" else (u.max() - u[covered].min()) / np.ptp(u)
        assert share == pytest.approx(pct / 100, abs=0.02), (pct, share)
        assert not covered[u == (u.max() if orientation == "h" else u.min())].any()  # the far side stays in view
        covered_share.append(covered.mean())
    assert covered_share == sorted(covered_share)


def test_the_stability_distractors_hide_part_of_the_object(tmp_path, data_dir):
    """The occluded stability sequences' "other" object and hand stand in front of the object,
    where the line of sight passes through them, 0.55 m or more from the camera: the hidden truth's
    share of the object's pixels hidden (the object rendered alone against the scene) is a part,
    neither nothing (until 2026-12-22 both stood below the line of sight and hid nothing) nor all."""
    mesh = {"lego": meshes.load_mesh(data_dir / "objects/lego/model.ply")}
    others = {o: meshes.load_mesh(data_dir / f"objects/{o}/model.ply")
              for o in ("ycb_003_cracker_box", "ycb_035_power_drill", "ycb_077_rubiks_cube")}
    cfg = {**CFG, "durations_s": {**CFG["durations_s"], "stability": 0.1}}
    for k in (1, 3):
        name = f"lego-stability_occluded_{k}"
        out = tmp_path / name
        summary = simulate.simulate_session(name, out / "raw", out / "truth", out / "c.png", 7, cfg, mesh, others)
        assert 0.1 <= summary["hidden_share_median"] <= 0.85, (name, summary["hidden_share_median"])
        truth = json.loads((out / "truth/truth.json").read_text())
        assert truth["hidden_share_median"] == summary["hidden_share_median"]
        m = simulate.SessionMotion(plan.parse_session(name), simulate.make_rig(7, (320, 180)),
                                   simulate.make_object_body("lego", mesh["lego"], 7), np.random.default_rng(k),
                                   dict(cfg["durations_s"]), others, 2)
        eye = m.static["knt"][:3, 3]
        assert "distractor_0" in m.static and "hand_rest" in m.static
        for body in ("distractor_0", "hand_rest"):
            assert np.linalg.norm(m.static[body][:3, 3] - eye) >= 0.5


def test_sight_fraction_known_answers():
    """The line from a point 0.1 m high to a camera 0.5 m high passes 0.2 m high at a quarter of
    the way: an occluder 0.2 m tall stands there at the most; one lower than the point never
    reaches it; a camera level with the point gives the largest fraction allowed."""
    target, eye = np.array([0.0, 0.0, 0.1]), np.array([0.0, -0.8, 0.5])
    assert simulate.sight_fraction(target, eye, 0.2, 0.3) == pytest.approx(0.25)
    assert simulate.sight_fraction(target, eye, 0.45, 0.3) == pytest.approx(0.3)
    assert simulate.sight_fraction(target, eye, 0.05, 0.3) is None
    assert simulate.sight_fraction(target, [0.0, -0.8, 0.1], 0.15, 0.3) == pytest.approx(0.3)
