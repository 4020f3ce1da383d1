"""The tracker interface, the protocols and the per-frame measures, checked against direct counts."""
import numpy as np
import pytest

from sixdof.camera import Intrinsics
from sixdof.geometry import pose_from_rotvec
from sixdof.metrics import binned_medians, ground_truth_speed, jitter, tracking_errors
from sixdof.protocols import protocol_for, run_protocol
from sixdof.trackers import Frame, GroundTruthTracker, StaticTracker, Tracker, load_tracker

INTR = Intrinsics(500.0, 500.0, 31.5, 23.5, 64, 48)


def frames(n):
    return [Frame(i, np.zeros((48, 64, 3), np.uint8), np.zeros((48, 64), np.float32), INTR, i / 30.0) for i in range(n)]


def moving_gt(n, step_mm=2.0, step_deg=1.0):
    """An object moving along x by step_mm and turning about y by step_deg per frame."""
    return np.stack([pose_from_rotvec([0, np.deg2rad(step_deg * i), 0], [0.001 * step_mm * i, 0, 0.8]) for i in range(n)])


def test_ground_truth_tracker_scores_zero():
    gt = moving_gt(60)
    valid = np.ones(60, bool)
    valid[30:33] = False
    for protocol in ("no_reset", "reset", "failures"):
        out = run_protocol(GroundTruthTracker(), frames(60), gt, valid, protocol)
        _, mm, deg = tracking_errors(out["pose"], gt, valid, out["reset"])
        assert mm.max() == 0 and deg.max() < 1e-6 and not out["failure"].any()


def test_static_tracker_under_reset_every_15_frames():
    n = 50
    gt = moving_gt(n)
    out = run_protocol(StaticTracker(), frames(n), gt, np.ones(n, bool), "reset")
    assert np.nonzero(out["reset"])[0].tolist() == [0, 15, 30, 45]
    idx, mm, deg = tracking_errors(out["pose"], gt, np.ones(n, bool), out["reset"])
    # a static tracker's error is how far the object moved since the last reset
    since = idx - 15 * (idx // 15)
    assert np.allclose(mm, 2.0 * since) and np.allclose(deg, 1.0 * since)
    # and it has no jitter at all when never reset
    out = run_protocol(StaticTracker(), frames(n), gt, np.ones(n, bool), "no_reset")
    i, jmm, jdeg = jitter(out["pose"])
    assert i.min() == 21 and jmm.max() == 0 and jdeg.max() == 0


def test_failures_are_counted_and_reset():
    # 5 mm per frame: a static tracker exceeds 3 cm from the 7th frame after a reset on; the
    # failure is declared on the 8th consecutive such frame, and the next frame is a reset
    n = 60
    gt = moving_gt(n, step_mm=5.0, step_deg=0.0)
    out = run_protocol(StaticTracker(), frames(n), gt, np.ones(n, bool), "failures")
    resets, fails = np.nonzero(out["reset"])[0], np.nonzero(out["failure"])[0]
    assert resets.tolist()[:3] == [0, 15, 30] and fails.tolist()[:2] == [14, 29]
    assert len(fails) == len(resets) - 1 or len(fails) == len(resets)


def test_resets_wait_for_a_valid_ground_truth():
    gt = moving_gt(40)
    valid = np.ones(40, bool)
    valid[:3] = False
    valid[15:18] = False
    out = run_protocol(StaticTracker(), frames(40), gt, valid, "reset")
    assert np.nonzero(out["reset"])[0].tolist() == [3, 18, 33]
    assert np.isnan(out["pose"][:3]).all()


def test_speed_and_bins():
    gt = moving_gt(10, step_mm=3.0, step_deg=2.0)
    valid = np.ones(10, bool)
    valid[5] = False
    mm, deg = ground_truth_speed(gt, valid)
    assert np.isnan(mm[[0, 5, 6]]).all() and np.allclose(mm[[1, 2, 3, 4, 7, 8, 9]], 3.0)
    assert np.allclose(deg[[1, 9]], 2.0)
    med, count = binned_medians([1, 2, 3, 10, np.nan], [0.5, 1.0, 1.5, 3.0, 1.0], [0, 1, 2, 4])
    assert med[0] == 1.5 and med[1] == 3 and med[2] == 10 and count.tolist() == [2, 1, 1]


def test_protocols_of_the_paper():
    assert protocol_for("stability", {"kind": "near"}) == "no_reset"
    assert protocol_for("occlusion", {"occlusion_percent": 30}) == "reset"
    assert protocol_for("interaction", {"motion": "full"}) == "reset"
    assert protocol_for("interaction", {"motion": "hard"}) == "failures"


class Broken(Tracker):
    name = "broken"

    def reset(self, frame, pose):
        pass

    def track(self, frame):
        return np.full((4, 4), np.nan)


def test_bad_trackers_are_named():
    with pytest.raises(ValueError, match="broken.*frame 1"):
        run_protocol(Broken(), frames(5), moving_gt(5), np.ones(5, bool), "no_reset")
    with pytest.raises(ValueError, match="module:Class"):
        load_tracker("nonsense")
    with pytest.raises(ValueError, match="cannot load"):
        load_tracker("sixdof.trackers:NoSuchTracker")
    with pytest.raises(ValueError, match="not a sixdof.trackers.Tracker"):
        load_tracker("sixdof.trackers:Frame")
    assert load_tracker("test_tracking:Broken").name == "broken"
    assert isinstance(load_tracker("static"), StaticTracker)
    with pytest.raises(ValueError, match="protocol"):
        run_protocol(StaticTracker(), frames(3), moving_gt(3), np.ones(3, bool), "sometimes")


# ------------------------------------------------------------------ trackers on rendered frames
def rendered_frames(mesh_path, poses, intr):
    """Frames of the object alone rendered at ``poses`` (a clean, perfectly registered RGB-D)."""
    from sixdof.meshes import load_mesh
    from sixdof.render import get_renderer

    r = get_renderer()
    r.add_mesh("test_observed", load_mesh(mesh_path))
    out = []
    for i, T in enumerate(poses):
        res = r.render([("test_observed", T)], intr)
        out.append(Frame(i, res.rgb, res.depth, intr, i / 30.0))
    return out


CAM = Intrinsics(540.0, 540.0, 159.5, 119.5, 320, 240)


def slow_motion(n):
    return np.stack([pose_from_rotvec([0.3 + 0.01 * i, 0.5, 0.2 - 0.01 * i], [0.002 * i - 0.02, 0.001 * i, 0.7]) for i in range(n)])


def test_icp_tracker_follows_a_rendered_object(data_dir):
    from sixdof.trackers.render_compare import ICPTracker

    gt = slow_motion(12)
    fr = rendered_frames(data_dir / "objects/dog/model.ply", gt, CAM)
    out = run_protocol(ICPTracker(data_dir / "objects/dog/model.ply", 0.187), fr, gt, np.ones(12, bool), "no_reset")
    _, mm, deg = tracking_errors(out["pose"], gt, np.ones(12, bool), out["reset"])
    static = run_protocol(StaticTracker(), fr, gt, np.ones(12, bool), "no_reset")
    _, smm, _ = tracking_errors(static["pose"], gt, np.ones(12, bool), static["reset"])
    assert np.median(mm) < 3.0 and np.median(deg) < 2.0 and mm[-1] < 0.3 * smm[-1]


def test_deep_tracker_sees_what_training_pairs_show(data_dir, tmp_path):
    """The tracker's two inputs at the true pose: the render (x_pred) and the observed crop
    (x_obs) of a frame rendered at that pose agree, as image A and a clean image B do."""
    from sixdof.synth import PairSpec, synthesize
    from sixdof.trackers.render_compare import DeepTracker
    from sixdof.training import train_model

    mesh = data_dir / "objects/lego/model.ply"
    synthesize(tmp_path / "p.zarr", "lego", mesh, 0.12, 32, PairSpec(crop_px=32), seed=0, processes=1, chunk_pairs=32)
    train_model([tmp_path / "p.zarr"], tmp_path / "m", {"architecture": "garon2018", "width": 0.125}, epochs=1,
                batch_size=8, device="cpu")
    gt = slow_motion(4)
    fr = rendered_frames(mesh, gt, CAM)
    tracker = DeepTracker(tmp_path / "m", mesh, 0.12, iterations=2)
    a, da, b, db = (x[0] for x in tracker.inputs(fr[0], gt[0][None]))
    obj = (da < 0.5) & (db < 0.5)
    assert obj.sum() > 50 and ((da < 0.5) ^ (db < 0.5)).mean() < 0.05   # same silhouette
    assert np.median(np.abs(da[obj] - db[obj])) < 0.002                 # same depth, metres
    out = run_protocol(tracker, fr, gt, np.ones(4, bool), "reset")
    assert np.isfinite(out["pose"]).all() and out["reset"].tolist() == [True, False, False, False]
    assert tracker.metadata()["iterations"] == 2 and tracker.metadata()["objects"] == ["lego"]
    # pose samples: one batched step is the mean of single steps from each offset start
    from sixdof.geometry import apply_pose_change, mean_pose
    from sixdof.trackers.render_compare import pose_sample_offsets

    sampled = DeepTracker(tmp_path / "m", mesh, 0.12, iterations=1, pose_samples=4)
    single = DeepTracker(tmp_path / "m", mesh, 0.12, iterations=1)
    start = apply_pose_change(gt[0], [0.004, -0.002, 0.003], [0.02, 0.0, -0.03])
    sampled.reset(fr[1], start)
    got = sampled.track(fr[1])
    ends = []
    for o in sampled.offsets:
        single.reset(fr[1], apply_pose_change(start, o[:3], o[3:]))
        ends.append(single.track(fr[1]))
    assert np.allclose(got, mean_pose(np.stack(ends)), atol=1e-5) and sampled.metadata()["pose_samples"] == 4
    # the depth check: the pose it keeps fits the frame's depth no worse than where it started
    from sixdof.trackers.render_compare import truncated_depth_residual

    checked = DeepTracker(tmp_path / "m", mesh, 0.12, iterations=2, pose_samples=4, depth_check_mm=20.0)

    def cost(P, frame):
        win = checked.crops.window(P, frame.intrinsics)
        _, _, _, dep, msk = checked.crops.render(P, frame.intrinsics, rgb=False)
        return truncated_depth_residual(checked.crops.observed(frame, win)[1], dep[None], msk[None], 0.02)[0]

    for k in (1, 2, 3):
        checked.reset(fr[k], start)
        before = cost(start, fr[k])
        got = checked.track(fr[k])
        assert np.isfinite(got).all() and cost(got, fr[k]) <= before + 1e-9
    assert sum(checked.stats().values()) == 6 and set(checked.stats()) == {"full", "half", "rotation", "none"}
    # one prediction: the shortcuts (the render at P reused, the loop stopped once no step is kept)
    # give the poses and counts of the plain loop, where every iteration renders all four
    # candidates. The trained model, then a network that always predicts a multiple of the
    # change from the start to the truth: 1x (the full step fits), 2x (the half step), 0.5x; and,
    # from a start 18 degrees off, one that predicts the true rotation with a translation 15 mm
    # off (the rotation alone fits, by more than its significance test asks).
    import torch

    from sixdof.geometry import pose_change_between
    from sixdof.synth import decode_labels, encode_labels
    from sixdof.trackers.render_compare import STEPS, best_step, step_candidates

    class Constant(torch.nn.Module):
        def __init__(self, y):
            super().__init__()
            self.y = torch.as_tensor(y)

        def forward(self, xa, xb):
            return self.y.expand(len(xa), 6)

    fast = DeepTracker(tmp_path / "m", mesh, 0.12, iterations=3, depth_check_mm=20.0)
    dt_m, dr_rad = fast.meta["dt_m"], np.deg2rad(fast.meta["dr_deg"])
    plain_counts = dict.fromkeys(STEPS, 0)
    for k, f in [(1, None), (2, None), (3, None), (1, 1.0), (2, 2.0), (3, 0.5), (2, "rotation")]:
        s0 = start if f != "rotation" else apply_pose_change(gt[k], [0.002, -0.001, 0.001], [0.25, 0.0, -0.2])
        if f is not None:
            d_t, r_v = pose_change_between(s0, gt[k])
            d_t, r_v = (d_t + [0.015, 0.0, 0.0], r_v) if f == "rotation" else (f * d_t, f * r_v)
            fast.net = Constant(encode_labels(d_t, r_v, dt_m, dr_rad))
        fast.reset(fr[k], s0)
        got = fast.track(fr[k])
        P = s0
        for _ in range(3):
            xa, xb = fast.tensors(*fast.inputs(fr[k], P[None]))
            with torch.inference_mode():
                y = fast.net(xa, xb).numpy()
            dt, rv = decode_labels(y, dt_m, dr_rad)
            cand = step_candidates(P, apply_pose_change(P[None], dt, rv)[0])
            win = fast.crops.window(P, fr[k].intrinsics)
            crop = fr[k].intrinsics.cropped(*win, fast.crops.S)
            _, dep, msk = fast.crops.r.render_tiles(fast.crops.key, cand, [crop] * len(cand), rgb=False)
            i = best_step(fast.crops.observed(fr[k], win)[1], dep, msk, 0.02)
            plain_counts[STEPS[i]] += 1
            P = cand[i]
        assert np.allclose(got, P, atol=1e-6)
    assert fast.stats() == plain_counts and min(plain_counts.values()) > 0, plain_counts
    assert checked.metadata()["depth_check_mm"] == 20.0 and sampled.metadata()["depth_check_mm"] is None
    assert sampled.stats() == {}
    off = pose_sample_offsets(5, 0.003, 0.05)
    assert off.shape == (5, 6) and np.allclose(off.sum(axis=0), 0) and np.allclose(off[-1], 0)
    assert np.array_equal(off, pose_sample_offsets(5, 0.003, 0.05)) and not pose_sample_offsets(1, 1, 1).any()
    with pytest.raises(ValueError, match="at least 1"):
        pose_sample_offsets(0, 0.003, 0.05)


def test_truncated_depth_residual_known_answer():
    """Hand-computed means: residuals 5 mm and 1 mm, a hole and an occluder in front count the
    truncation (20 mm); a render with too few pixels scores infinity."""
    from sixdof.trackers.render_compare import truncated_depth_residual

    obs = np.array([[1.000, 1.004, 0.0], [0.5, 2.0, 2.0]])
    ren = np.full((2, 2, 3), 1.005)
    mask = np.zeros((2, 2, 3), bool)
    mask[0, 0, :2] = True                      # residuals 5 mm and 1 mm
    mask[1] = [[True, True, True], [True, False, False]]  # 5, 1, hole (20), occluder 505 -> 20
    c = truncated_depth_residual(obs, ren, mask, 0.02, min_pixels=2)
    assert np.allclose(c, [(0.005 + 0.001) / 2, (0.005 + 0.001 + 0.02 + 0.02) / 4])
    assert np.isinf(truncated_depth_residual(obs, ren, mask, 0.02, min_pixels=3)[0])


def test_best_step_keeps_the_estimate_where_the_depth_says_nothing():
    """The depth check's choice: the candidate of the lowest cost, and where the costs tie (every
    candidate hidden behind an occluder: all count the truncation) the smaller step, not the
    network's step, which such an observation does not support."""
    from sixdof.trackers.render_compare import STEPS, best_step

    ren = np.full((len(STEPS), 4, 4), 1.0)
    mask = np.ones((len(STEPS), 4, 4), bool)
    hidden = np.full((4, 4), 0.7)              # a panel 30 cm in front of every candidate
    assert STEPS[best_step(hidden, ren, mask, 0.02)] == "none"
    fits = ren.copy()
    fits[0] = 1.004                            # only the full step's render fits a visible object at 1.004 m
    obs = np.full((4, 4), 1.004)
    assert STEPS[best_step(obs, fits, mask, 0.02)] == "full"
    fits[1] = 1.004                            # the full and the half step fit alike: the half step
    assert STEPS[best_step(obs, fits, mask, 0.02)] == "half"
    fits[2] = 1.004                            # the rotation alone too, but it gains nothing over the
    assert STEPS[best_step(obs, fits, mask, 0.02)] == "half"  # half step: not kept on a tie


def test_the_rotation_alone_is_kept_only_where_the_pixels_support_it():
    """Known answers for the significance rule of the rotation-alone candidate: a gain on every
    pixel is kept; the same mean gain carried by a few pixels among many that favour the other
    candidate is not (its mean over the 400 pixels beats the other candidates', the paired test
    does not: a mean gain of 0.28 mm against 1.96 standard errors of 0.16 mm); with the rule off
    (z 0) the lower mean wins."""
    from sixdof.trackers.render_compare import STEPS, best_step, truncated_depth_residual

    S = 20
    obs = np.full((S, S), 1.0)
    ren = np.full((len(STEPS), S, S), 1.0 + 0.01)   # every candidate 10 mm off ...
    mask = np.ones((len(STEPS), S, S), bool)
    ren[STEPS.index("rotation")] = 1.0 + 0.006       # ... but the rotation alone 6 mm: kept
    assert STEPS[best_step(obs, ren, mask, 0.02)] == "rotation"
    ren[STEPS.index("rotation")] = 1.0 + 0.0108      # 0.8 mm worse on most pixels ...
    ren[STEPS.index("rotation"), :2, :] = 1.0        # ... and 10 mm better on 40 of 400
    c = truncated_depth_residual(obs, ren, mask, 0.02)
    assert c[STEPS.index("rotation")] < np.delete(c, STEPS.index("rotation")).min()  # a lower mean cost ...
    assert STEPS[best_step(obs, ren, mask, 0.02)] == "none"   # ... not significant: the tie of the rest
    assert STEPS[best_step(obs, ren, mask, 0.02, rotation_z=0.0)] == "rotation"


def test_a_mostly_hidden_estimate_keeps_its_translation():
    """Known answers for the heavy-occlusion rule: a panel hides 75 % of the estimate's pixels and
    the network's full step slides the silhouette so that the visible sliver fits a surface
    exactly (15 mm closer than the estimate's render). On the mean cost the step wins; with three
    quarters of the object hidden the check keeps the translation: the estimate, or the rotation
    alone where it gains significantly on the estimate. Above 1 the rule is off."""
    from sixdof.trackers.render_compare import STEPS, best_step, hidden_share, truncated_depth_residual

    S = 20
    obs = np.full((S, S), 1.015)
    obs[:15] = 0.7                                   # the panel, 30 cm in front
    ren = np.full((len(STEPS), S, S), 1.0)
    mask = np.ones((len(STEPS), S, S), bool)
    ren[STEPS.index("full"), 15:] = 1.015            # the full step fits the sliver
    none = STEPS.index("none")
    assert hidden_share(obs, ren[none], mask[none], 0.02) == pytest.approx(0.75)
    c = truncated_depth_residual(obs, ren, mask, 0.02)
    assert np.argmin(c) == STEPS.index("full")       # the lowest mean cost ...
    assert STEPS[best_step(obs, ren, mask, 0.02)] == "none"   # ... but three quarters hidden
    assert STEPS[best_step(obs, ren, mask, 0.02, hidden=1.5)] == "full"
    ren[STEPS.index("rotation"), 15:] = 1.015        # the rotation alone fits it too: significant
    assert STEPS[best_step(obs, ren, mask, 0.02)] == "rotation"
    obs[:15] = 1.0                                    # nothing hidden: the rule does not apply
    assert hidden_share(obs, ren[none], mask[none], 0.02) == 0.0
    assert STEPS[best_step(obs, ren, mask, 0.02)] == "full"   # the rotation ties it: no gain, the full step


@pytest.fixture(scope="module")
def dog_pairs(data_dir, tmp_path_factory):
    """A pair store of dog at the Tan et al. forest's default sampling (uniform, 20 mm, 10 deg),
    without the capture augmentations: the tests' frames are clean renders of the object alone."""
    from sixdof.synth import PairSpec, synthesize

    clean = dict.fromkeys(PairSpec().augment, 0.0)  # every augmentation off
    out = tmp_path_factory.mktemp("pairs") / "dog-uniform2017-dt20-dr10.zarr"
    synthesize(out, "dog", data_dir / "objects/dog/model.ply", 0.187, 1536,
               PairSpec(crop_px=48, dt_m=0.02, dr_deg=10.0, sampler="uniform2017", augment=clean), seed=0, processes=2)
    return out


def test_random_forest_tracker_follows_a_rendered_object(data_dir, tmp_path, dog_pairs):
    from sixdof.trackers.tan2015 import RandomForestTracker, train_forest

    mesh = data_dir / "objects/dog/model.ply"
    gt = slow_motion(12)
    fr = rendered_frames(mesh, gt, CAM)
    meta = train_forest(tmp_path / "forest", dog_pairs, n_train=5000, n_trees=20, threads=2)
    assert meta["trees"] == 20 and meta["n_train"] == 1536 and meta["crop_px"] == 48 and meta["train_mse"] < 0.2
    assert meta["dt_m"] == 0.02 and meta["dr_deg"] == 10.0 and meta["sampler"] == "uniform2017"
    tracker = RandomForestTracker(tmp_path / "forest", mesh, 0.187)
    out = run_protocol(tracker, fr, gt, np.ones(12, bool), "no_reset")
    _, mm, deg = tracking_errors(out["pose"], gt, np.ones(12, bool), out["reset"])
    static = run_protocol(StaticTracker(), fr, gt, np.ones(12, bool), "no_reset")
    _, smm, sdeg = tracking_errors(static["pose"], gt, np.ones(12, bool), static["reset"])
    assert np.median(mm) < 0.5 * np.median(smm), (mm, smm)


def test_prediction_files_round_trip_and_export(tmp_path):
    from sixdof.exchange import read_pose_csv, write_pose_csv
    from sixdof.predictions import read_predictions, write_predictions

    gt = moving_gt(20)
    valid = np.ones(20, bool)
    valid[:2] = False
    out = run_protocol(StaticTracker(), frames(20), gt, valid, "reset")
    write_predictions(tmp_path / "p.parquet", out, np.arange(20) / 30.0, StaticTracker().metadata())
    back, meta = read_predictions(tmp_path / "p.parquet")
    assert meta["name"] == "static" and np.array_equal(back["reset"], out["reset"])
    assert np.array_equal(np.isnan(back["pose"]), np.isnan(out["pose"]))
    assert np.allclose(back["pose"][2:], out["pose"][2:]) and np.array_equal(back["time_s"], out["time_s"])
    write_pose_csv(tmp_path / "prediction_pose.csv", back["pose"])     # the release's format
    assert np.allclose(read_pose_csv(tmp_path / "prediction_pose.csv")[2:], out["pose"][2:])
    (tmp_path / "bad.parquet").write_bytes(b"PAR1 no")
    with pytest.raises(ValueError, match="bad.parquet"):
        read_predictions(tmp_path / "bad.parquet")
    import pandas as pd

    pd.DataFrame({"frame": [0]}).to_parquet(tmp_path / "other.parquet")
    with pytest.raises(ValueError, match="other.parquet: not a prediction file"):
        read_predictions(tmp_path / "other.parquet")


def test_saved_forest_predicts_as_scikit_learn_and_loads_without_pickle(tmp_path, rng):
    """The forest's arrays (sixdof.trackers.tan2015) reproduce scikit-learn's own prediction,
    and a file that is not a forest is refused by name."""
    from sklearn.ensemble import RandomForestRegressor

    from sixdof.trackers.tan2015 import forest_arrays, load_forest, predict_forest

    X = rng.normal(size=(400, 30)).astype(np.float32)
    Y = np.column_stack([np.sin(X[:, k]) + 0.1 * X[:, k + 1] for k in range(6)])
    f = RandomForestRegressor(n_estimators=7, min_samples_leaf=3, max_features=0.3, random_state=0).fit(X, Y)
    arrays = forest_arrays(f)
    Xt = rng.normal(size=(200, 30)).astype(np.float32)
    assert np.allclose(predict_forest(arrays, Xt), f.predict(Xt), atol=1e-12)
    d = tmp_path / "forest"
    d.mkdir()
    np.savez(d / "forest.npz", **arrays)
    (d / "model.json").write_text('{"format": "sixdof-forest", "format_version": 2, "features": 30}')
    back, _ = load_forest(d)
    assert np.allclose(predict_forest(back, Xt), f.predict(Xt), atol=1e-12)
    (d / "model.json").write_text('{"format": "sixdof-forest", "format_version": 1, "features": 30}')
    with pytest.raises(ValueError, match="model.json: forest format version 1, expected 2"):
        load_forest(d)  # a forest of the old format (fitted on renders of the object alone)
    (d / "model.json").write_text('{"format": "sixdof-forest", "format_version": 2, "features": 30}')
    with open(d / "forest.npz", "wb") as fh:  # a pickled object array under the forest's name
        np.save(fh, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="forest.npz: not a readable forest"):
        load_forest(d)


def test_a_tracker_lost_behind_the_camera_keeps_its_estimate(data_dir, tmp_path, dog_pairs):
    """An estimate that ran off behind the camera cannot be rendered or cropped: the tracker keeps
    it (and the protocol's failure rule resets it) instead of ending the tracking job."""
    from sixdof.trackers.render_compare import ICPTracker
    from sixdof.trackers.tan2015 import RandomForestTracker, train_forest

    gt = slow_motion(3)
    fr = rendered_frames(data_dir / "objects/dog/model.ply", gt, CAM)
    lost = gt[0].copy()
    lost[2, 3] = -0.27
    train_forest(tmp_path / "f", dog_pairs, n_train=64, n_trees=2)
    for tracker in (ICPTracker(data_dir / "objects/dog/model.ply", 0.187),
                    RandomForestTracker(tmp_path / "f", data_dir / "objects/dog/model.ply", 0.187)):
        tracker.reset(fr[0], lost)
        assert np.array_equal(tracker.track(fr[1]), lost)


def _oracle(poses):
    """The ground-truth sanity tracker given these poses: whatever its start, it returns them."""
    tracker = GroundTruthTracker()
    tracker.ground_truth = poses
    return tracker


def test_alpha_beta_filter_known_answers():
    """alpha 1, beta 0 passes the estimates through; beta 0 trails a constant velocity u by
    u (1 - alpha) / alpha; beta > 0 tracks it with no lag; a reset clears the velocity."""
    from sixdof.metrics import rotation_error_deg, translation_error_m
    from sixdof.trackers.filters import AlphaBetaFilter

    n = 80
    gt = moving_gt(n, step_mm=10.0, step_deg=0.0)
    fr = frames(n)

    def run(at, ar, beta):
        f = AlphaBetaFilter(_oracle(gt), at, ar, beta)
        f.reset(fr[0], gt[0])
        return np.stack([gt[0]] + [f.track(x) for x in fr[1:]]), f

    out, _ = run(1.0, 1.0, 0.0)
    assert np.abs(out - gt).max() < 1e-12
    out, _ = run(0.5, 0.5, 0.0)
    assert np.isclose(out[-1, 0, 3], gt[-1, 0, 3] - 0.010 * (1 - 0.5) / 0.5, atol=1e-9)   # the lag: 10 mm
    out, f = run(0.5, 0.5, 0.2)
    assert translation_error_m(out[-1], gt[-1]) < 1e-6 and np.isclose(f.v_t[0], 0.010, atol=1e-6)
    f.reset(fr[0], gt[0])
    assert not f.v_t.any() and not f.v_r.any()
    spin = moving_gt(n, step_mm=0.0, step_deg=3.0)                              # rotation: the same
    f = AlphaBetaFilter(_oracle(spin), 1.0, 0.5, 0.2)
    f.reset(fr[0], spin[0])
    last = [f.track(x) for x in fr[1:]][-1]
    assert rotation_error_deg(last, spin[-1]) < 1e-4
    with pytest.raises(ValueError, match="alpha_r must be in"):
        AlphaBetaFilter(_oracle(gt), 1.0, 0.0, 0.1)
