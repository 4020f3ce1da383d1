"""Capture stages on small simulated sessions: the chain with the true calibration reproduces the
true poses, gaps are flagged, and bad inputs get clear errors."""
import json
import re
import shutil

import numpy as np
import pytest

from conftest import simulator_config
from sixdof import capture, kinect, meshes, simulate
from sixdof.calibration import CalibrationError
from sixdof.geometry import inverse, s_to_ms
from sixdof.ground_truth import ground_truth, read_poses
from sixdof.metrics import pose_errors

CFG = simulator_config((640, 360), pivot_s=4.0)


@pytest.fixture(scope="module")
def sim(tmp_path_factory, data_dir):
    root = tmp_path_factory.mktemp("cap")
    mesh = {"dog": meshes.load_mesh(data_dir / "objects/dog/model.ply")}
    for name in ("dog-stability_near_2", "dog-interaction_full", "calib_pivot_0", "calib_pivot_1", "calib_pivot_2"):
        simulate.simulate_session(name, root / "raw" / name, root / "truth" / name, root / f"{name}.png", 5, CFG, mesh)
    truth = json.loads((root / "truth/dog-stability_near_2/truth.json").read_text())
    (root / "kinect.json").write_text(json.dumps({"T_kntm_to_knt": inverse(np.array(truth["T_knt_to_kntm"])).tolist()}))
    (root / "sync.json").write_text(json.dumps({"delta_s": truth["delta_s"]}))
    (root / "objcal.json").write_text(json.dumps({"T_obj_to_objm": truth["T_obj_to_objm"]}))
    return root


def gt_errors(sim, name, raw=None, smooth_ms=0.0):
    raw = raw or sim / "raw" / name
    out = sim / f"{name}.parquet"
    ground_truth(raw, sim / "kinect.json", sim / "sync.json", sim / "objcal.json", out, smooth_ms=smooth_ms)
    _, _, est, valid = read_poses(out)
    true = np.load(sim / "truth" / name / "frames.npz")["T_obj_to_knt"]
    return (*pose_errors(est[valid], true[valid]), valid, est)


def test_chain_with_true_calibration_gives_the_true_poses(sim):
    t_mm, r_deg, valid, _ = gt_errors(sim, "dog-stability_near_2")
    assert valid.all()
    assert np.median(t_mm) < 0.5 and np.median(r_deg) < 0.2    # Vicon noise only
    t_mm, r_deg, valid, _ = gt_errors(sim, "dog-interaction_full")
    assert np.median(t_mm) < 2.0 and np.median(r_deg) < 1.0    # moving: noisier markers
    # the local fit of the Vicon trajectory takes out much of that noise, and no motion
    s_mm, s_deg, _, _ = gt_errors(sim, "dog-interaction_full", smooth_ms=40.0)
    assert np.median(s_deg) < 0.8 * np.median(r_deg) and np.median(s_mm) < np.median(t_mm) + 0.05


def test_untracked_frames_are_flagged(sim, tmp_path):
    raw = tmp_path / "dog-stability_near_2"
    shutil.copytree(sim / "raw/dog-stability_near_2", raw)
    lines = (raw / "vicon.csv").read_text().splitlines()
    # blank the object's segment (columns after the Kinect's 6) for 20 Vicon frames in the middle
    data = [i for i, ln in enumerate(lines) if ln[:1].isdigit()]
    seg_rows = [i for i in data if i < lines.index("Trajectories")]
    for i in seg_rows[40:60]:
        cells = lines[i].split(",")
        cells[8:14] = [""] * 6
        lines[i] = ",".join(cells)
    (raw / "vicon.csv").write_text("\n".join(lines) + "\n")
    shutil.copytree(sim / "truth/dog-stability_near_2", sim / "truth" / "gap_case", dirs_exist_ok=True)
    out = tmp_path / "gt.parquet"
    ground_truth(raw, sim / "kinect.json", sim / "sync.json", sim / "objcal.json", out)
    _, t, est, valid = read_poses(out)
    assert 0 < (~valid).sum() < len(valid)
    assert np.isnan(est[~valid]).all() and np.isfinite(est[valid]).all()


def test_pivot_on_simulated_session(sim, tmp_path):
    out = capture.pivot_calibration([sim / f"raw/calib_pivot_{k}" for k in range(3)], tmp_path / "pivot.json")
    truth = json.loads((sim / "truth/calib_pivot_1/truth.json").read_text())
    corners_true = np.array(truth["corners_brd_m"])
    for c in out["corners"]:
        assert np.linalg.norm(np.array(c["corner_brd_m"]) - corners_true[c["corner_index"]]) < 0.0007
        assert c["radius_error_mm"] < 0.7
    # the whole printed pattern is placed in the board frame from three corners
    est = np.array(out["T_pattern_to_brd"])
    assert np.allclose(est[:3, 3], np.array(truth["T_pattern_to_brd"])[:3, 3], atol=0.001)


def test_no_board_detected(sim, tmp_path):
    raw = tmp_path / "dog-stability_near_2"
    shutil.copytree(sim / "raw/dog-stability_near_2", raw)
    info = json.loads((raw / "session.json").read_text())
    info["board"] = {**simulate.BOARD, "inner_corners": [8, 5]}
    (raw / "session.json").write_text(json.dumps(info))
    with pytest.raises(CalibrationError, match=r"board was detected in 0 of 9 colour frames"):
        capture.detect_board_corners(raw, tmp_path / "c.npz")
    assert not (tmp_path / "c.npz").exists()


def test_ingest_summary_and_bad_session(sim, tmp_path):
    s = capture.ingest_session(sim / "raw/dog-interaction_full", tmp_path / "i.json")
    assert s["kinect_frames"] == 18 and 29 < s["kinect_fps"] < 31 and 2 < s["color_depth_lag_ms"] < 13
    raw = tmp_path / "bad" / "dog-interaction_full"
    shutil.copytree(sim / "raw/dog-interaction_full", raw)
    (raw / "kinect/color/000003.png").write_bytes(b"not a png")
    with pytest.raises(Exception, match="000003.png"):
        capture.ingest_session(raw, tmp_path / "j.json")
    assert not (tmp_path / "j.json").exists()


def test_smoothed_vicon_poses_are_exact_on_quadratic_motion_and_cut_noise():
    from scipy.spatial.transform import Rotation

    from sixdof.geometry import make_pose
    from sixdof.metrics import pose_errors
    from sixdof.vicon import segment_at

    t = np.arange(0, 1.0, 0.01)

    def pose(tt):  # translation quadratic in time, rotation about a fixed axis quadratic in angle
        return np.stack([make_pose(Rotation.from_rotvec([0.0, 0.0, 0.3 + 1.5 * x + 2.0 * x * x]).as_matrix(),
                                   [0.1 + x, -0.2 * x * x, 1.0 + 0.5 * x]) for x in tt])

    q = np.linspace(0.2, 0.8, 37)
    P, ok = segment_at(t, pose(t), q, 0.02, smooth_s=0.06)
    mm, deg = pose_errors(P, pose(q))
    assert ok.all() and mm.max() < 1e-6 and deg.max() < 1e-6
    # noisy samples of a static pose: the fit's error is well under the samples' own
    rng = np.random.default_rng(3)
    noisy = np.stack([make_pose(Rotation.from_rotvec(rng.normal(0, 0.01, 3)).as_matrix(), rng.normal(0, 0.001, 3))
                      for _ in t])
    raw_mm, raw_deg = pose_errors(segment_at(t, noisy, q, 0.02)[0], np.eye(4))
    fit_mm, fit_deg = pose_errors(segment_at(t, noisy, q, 0.02, smooth_s=0.06)[0], np.eye(4))
    assert np.median(fit_mm) < 0.8 * np.median(raw_mm) and np.median(fit_deg) < 0.8 * np.median(raw_deg)
    # a degree-4 fit in a wider window is exact on quartic motion too
    def quartic(tt):
        return np.stack([make_pose(Rotation.from_rotvec([0.0, 0.0, 0.3 + x + 0.5 * x ** 4]).as_matrix(),
                                   [x ** 4, -0.2 * x ** 3, 1.0]) for x in tt])

    P4, _ = segment_at(t, quartic(t), q, 0.02, smooth_s=0.14, order=4)
    assert pose_errors(P4, quartic(q))[0].max() < 1e-6 and pose_errors(P4, quartic(q))[1].max() < 1e-6
    # inverse-variance weights: samples fitted to fewer markers (noisier) count less
    few = np.arange(len(t)) % 2 == 0
    sigma = np.where(few, 0.01, 0.002)
    shaky = np.stack([make_pose(Rotation.from_rotvec(rng.normal(0, s, 3)).as_matrix(), rng.normal(0, s / 10, 3))
                      for s in sigma])
    uni_deg = pose_errors(segment_at(t, shaky, q, 0.02, smooth_s=0.06)[0], np.eye(4))[1]
    wtd_deg = pose_errors(segment_at(t, shaky, q, 0.02, smooth_s=0.06, weights=1 / sigma ** 2)[0], np.eye(4))[1]
    assert np.median(wtd_deg) < 0.7 * np.median(uni_deg)
    # a gap is still a gap
    gappy = pose(t)
    gappy[40:45] = np.nan
    _, ok = segment_at(t, gappy, np.array([0.42, 0.6]), 0.02, smooth_s=0.06)
    assert ok.tolist() == [False, True]


def test_the_leave_one_out_score_equals_refitting_without_each_sample_and_picks_the_fit():
    """loo_residuals' leverage identity against refitting without each sample (smoothed_poses);
    choose_smoothing picks a wide window for a slow noisy motion and a narrow one for a fast
    smooth one, apart for translation and rotation."""
    from scipy.spatial.transform import Rotation

    from sixdof.geometry import make_pose
    from sixdof.vicon import choose_smoothing, loo_residuals, smoothed_poses

    rng = np.random.default_rng(5)
    t = np.arange(0, 1.0, 0.01)

    def motion(tt, w_rad_s, v_m_s, sigma_deg, sigma_mm):
        return np.stack([make_pose((Rotation.from_rotvec([0.0, 0.2 * np.sin(w_rad_s * x), w_rad_s * x / 3]) *
                                    Rotation.from_rotvec(np.deg2rad(rng.normal(0, sigma_deg, 3)))).as_matrix(),
                                   np.array([v_m_s * np.sin(4 * x), 0.01 * x, 1.0]) + rng.normal(0, sigma_mm / 1000, 3))
                         for x in tt])

    P = motion(t, 3.0, 0.2, 0.3, 0.5)
    w = rng.integers(3, 8, len(t)).astype(float)
    P[37] = np.nan                                                        # a gap is left out, not scored
    span = (0.3, 0.7)
    sq_t, sq_r, n = loo_residuals(t, P, 0.08, 2, w, span)
    ok = np.isfinite(P[:, 0, 0])
    ref_t, ref_r, ref_w = [], [], []
    for k in np.nonzero(ok & (t >= span[0]) & (t <= span[1]))[0]:
        keep = ok.copy()
        keep[k] = False
        fit = smoothed_poses(t[keep], P[keep], t[k:k + 1], 0.08, 2, w[keep])[0]
        ref_t.append(np.sum((fit[:3, 3] - P[k, :3, 3]) ** 2))
        ref_r.append(Rotation.from_matrix(fit[:3, :3].T @ P[k, :3, :3]).magnitude() ** 2)
        ref_w.append(w[k])
    assert n == len(ref_w)
    # the identity is exact for the translation; the rotation refit linearises about a neighbour
    # instead of the sample itself, which moves the score by a fraction of a per cent
    assert np.isclose(sq_t, np.dot(ref_w, ref_t) / np.sum(ref_w), rtol=1e-9)
    assert np.isclose(sq_r, np.dot(ref_w, ref_r) / np.sum(ref_w), rtol=1e-2)
    cands = [(0.03, 2), (0.08, 2), (0.2, 2)]
    slow = choose_smoothing(t, motion(t, 0.5, 0.01, 0.3, 1.0), cands)    # all but static, noisy: widest
    fast = choose_smoothing(t, motion(t, 12.0, 0.3, 0.01, 0.01), cands)  # fast, clean: narrowest
    assert slow["translation"] == slow["rotation"] == (0.2, 2)
    assert fast["translation"] == fast["rotation"] == (0.03, 2)
    assert [s[:2] for s in fast["scores"]] == cands
    both = choose_smoothing(t, np.stack([make_pose(a[:3, :3], b[:3, 3]) for a, b in
                                         zip(motion(t, 12.0, 0.0, 0.01, 0.0), motion(t, 0.5, 0.01, 0.0, 1.0))]), cands)
    assert both["rotation"] == (0.03, 2) and both["translation"] == (0.2, 2)


def test_the_ground_truth_keeps_its_fit_and_packaging_takes_it(sim, tmp_path):
    """A ground-truth table keeps the Vicon fit its cross-validation chose (read_fit, to the bit);
    a chain given that fit (Chain.use_fit, as packaging does) gives the very poses of a chain
    that chooses again; a fit that is not a candidate, or damaged metadata, is refused naming
    the file."""
    import pyarrow.parquet as pq

    from sixdof.ground_truth import FIT_KEY, read_fit, smoothing_candidates_s
    from sixdof.packaging import package_sequence

    name, cands_ms = "dog-interaction_full", [[20, 2], [60, 2], [140, 4]]
    raw, out = sim / "raw" / name, tmp_path / "gt.parquet"
    summary = ground_truth(raw, sim / "kinect.json", sim / "sync.json", sim / "objcal.json", out,
                           smooth_candidates_ms=cands_ms)
    cands = smoothing_candidates_s(cands_ms)
    chooser = capture.Chain(raw, sim / "kinect.json", sim / "sync.json", smooth_candidates=cands)
    chosen = chooser.smoothing("dog")
    fit = read_fit(out)
    assert fit == {"subject": "dog", "translation": chosen["translation"], "rotation": chosen["rotation"]}
    assert summary["fit_ms_degree"] == {k: [pytest.approx(float(s_to_ms(chosen[k][0]))), chosen[k][1]] for k in fit if k != "subject"}
    given = capture.Chain(raw, sim / "kinect.json", sim / "sync.json", smooth_candidates=cands)
    given.use_fit("dog", fit)
    t = kinect.open_recording(raw).times_s["depth"]
    a, ok_a = chooser.body_to_knt("dog", t)
    b, ok_b = given.body_to_knt("dog", t)
    assert (ok_a == ok_b).all() and ok_a.any() and np.array_equal(a[ok_a], b[ok_b])
    with pytest.raises(ValueError, match=r"dog's fit .*'rotation': \(0.1, 3\).* is not one of"):
        given.use_fit("dog", {"translation": fit["translation"], "rotation": (0.1, 3)})
    # packaging refuses a table made with other candidates before it reads anything else
    with pytest.raises(ValueError, match=rf"{re.escape(str(out))}: made with another Vicon fit .*rerun the ground truth"):
        package_sequence(raw, sim / "kinect.json", sim / "sync.json", "none.json", "none.json", out, "none.ply",
                         tmp_path / "s.zarr", tmp_path / "m.npz", tmp_path / "m.png", smooth_candidates_ms=[[30, 2]])
    assert not any(tmp_path.glob("s.zarr*")) and not (tmp_path / "m.npz").exists()
    table = pq.read_table(out)
    meta = dict(table.schema.metadata)
    for bad in (b"{", b'{"subject": "dog", "translation": [0.02, 2]}', b'{"subject": "dog", "translation": [-1, 2], '
                b'"rotation": [0.02, 2]}'):
        pq.write_table(table.replace_schema_metadata({**meta, FIT_KEY: bad}), tmp_path / "bad.parquet")
        with pytest.raises(ValueError, match=rf"{re.escape(str(tmp_path / 'bad.parquet'))}: metadata 'sixdof:vicon_fit'"):
            read_fit(tmp_path / "bad.parquet")
    pq.write_table(table.replace_schema_metadata({k: v for k, v in meta.items() if k != FIT_KEY}), tmp_path / "old.parquet")
    assert read_fit(tmp_path / "old.parquet") is None


def test_vicon_log_counts_the_reconstructed_markers_per_frame(tmp_path):
    from sixdof.vicon import read_vicon_csv, write_vicon_csv

    frames = np.arange(100, 104)
    pts = np.zeros((4, 3))
    m1, m2, m3 = pts.copy(), pts.copy(), pts.copy()
    m2[1] = np.nan
    m3[1:3] = np.nan
    other = pts.copy()
    path = write_vicon_csv(tmp_path / "v.csv", 100.0, frames, segments={"Obj:Obj": np.tile(np.eye(4), (4, 1, 1))},
                           markers={"Obj:M1": m1, "Obj:M2": m2, "Obj:M3": m3, "Kinect:K1": other})
    log = read_vicon_csv(path)
    assert log.reconstructed_markers("Obj").tolist() == [3, 1, 2, 3]
    assert log.reconstructed_markers("Board") is None
