"""The deep tracker's closed loop on held-out pairs (sixdof.closed_loop): which pairs are held out,
the score and the choice of iterations, the loop on a real store, bad files."""
import json

import numpy as np
import pytest
import torch

from sixdof.closed_loop import (
    choose_iterations,
    held_out_indices,
    iteration_scores,
    read_iterations,
    run_closed_loop,
    trained_on,
    validation_mask,
)

SPEC = {"crop_px": 32, "dt_m": 0.02}


def test_validation_mask_draws_its_share_from_the_seed():
    m = validation_mask(200, seed=3, store_index=1, val_fraction=0.1)
    assert m.dtype == bool and m.sum() == 20
    assert np.array_equal(m, validation_mask(200, 3, 1, 0.1))
    assert not np.array_equal(m, validation_mask(200, 3, 0, 0.1))     # each store its own split
    assert validation_mask(1, 3, 0, 0.5).sum() == 0 and validation_mask(2, 3, 0, 0.01).sum() == 1


def test_training_data_split_is_the_validation_mask(tmp_path, data_dir):
    from sixdof.synth import PairSpec, synthesize
    from sixdof.training import PairData

    synthesize(tmp_path / "p.zarr", "lego", data_dir / "objects/lego/model.ply", 0.12, 40, PairSpec(crop_px=16),
               seed=0, processes=1, chunk_pairs=20)
    data = PairData([tmp_path / "p.zarr", tmp_path / "p.zarr"], 0.25, seed=9)
    assert np.array_equal(data.val[1], validation_mask(40, 9, 1, 0.25)) and data.n_val == 20


def test_the_closed_loops_depth_check_keeps_the_pose_that_fits(data_dir):
    """Known answers: B's depth rendered at the true pose; of a wrong pose and the true one, the
    check keeps the true one whichever is the step, and the half step where it is the true one."""
    from sixdof.closed_loop import checked_steps
    from sixdof.geometry import apply_pose_change, make_pose
    from sixdof.synth import SYNTH_CAMERA, crop_windows, pair_mesh_renderer

    mesh = data_dir / "objects/lego/model.ply"
    r, key = pair_mesh_renderer(mesh, 32)
    true = make_pose(np.eye(3), [0.01, -0.02, 0.8])
    crops = crop_windows(true[None], 0.12, 0.1, SYNTH_CAMERA, 32)
    _, dep, msk = r.render_tiles(key, true[None], crops, rgb=False)
    assert msk.sum() > 100
    off = apply_pose_change(true, [0.012, 0.0, -0.01], [0.0, 0.15, 0.0])
    back = apply_pose_change(true, [-0.012, 0.0, 0.01], [0.0, -0.15, 0.0])  # true is half way to it from off
    got = checked_steps(r, key, np.stack([true, off, off]), np.stack([off, true, back]), crops * 3,
                        np.repeat(dep, 3, 0), 0.02)
    assert np.allclose(got[0], true) and np.allclose(got[1], true)
    assert np.allclose(got[2][:3, 3], true[:3, 3], atol=1e-4)  # the half step from off towards back


def test_pairs_seen_in_training_follow_the_recipe():
    """Pairs of a store are seen when a training store had the same object, seed and spec, except
    its validation split and anything past its size."""
    training = {"seed": 4, "val_fraction": 0.25,
                "pairs": [{"object": "mug", "n_pairs": 40, "seed": 1, "spec": SPEC},
                          {"object": "lego", "n_pairs": 40, "seed": 7, "spec": SPEC}]}
    recipe = {"object": "lego", "seed": 7, "spec": SPEC}
    seen = trained_on(training, recipe, 60)
    assert np.array_equal(seen[:40], ~validation_mask(40, 4, 1, 0.25)) and not seen[40:].any()
    assert not trained_on(training, {**recipe, "seed": 8}, 60).any()                       # other pairs
    assert not trained_on(training, {**recipe, "spec": {**SPEC, "dt_m": 0.03}}, 60).any()
    # the model it was fine-tuned from saw the rest of the validation split
    init = {"seed": 0, "val_fraction": 0.1, "pairs": [{"object": "lego", "n_pairs": 50, "seed": 7, "spec": SPEC}]}
    idx = held_out_indices({"training": training}, {**recipe, "n_pairs": 60}, {"training": init})
    both = np.ones(60, bool)
    both[:40] &= validation_mask(40, 4, 1, 0.25)
    both[:50] &= validation_mask(50, 0, 0, 0.1)
    assert idx.tolist() == np.nonzero(both)[0].tolist() and set(range(50, 60)) <= set(idx.tolist())
    assert held_out_indices({"training": training}, {**recipe, "n_pairs": 60}).tolist() == \
        sorted(set(np.nonzero(validation_mask(40, 4, 1, 0.25))[0]) | set(range(40, 60)))


def test_scores_and_the_choice_of_iterations():
    e_t = np.array([[0.03, 0.03], [0.01, 0.02], [0.01, 0.02]])     # metres; k = 0, 1, 2
    e_r = np.array([[10.0, 20.0], [5.0, 5.0], [4.0, 6.0]])         # degrees
    s = iteration_scores(e_t, e_r, dt_m=0.02, dr_deg=10.0)
    assert np.allclose(s, [np.median([1.5 + 1, 1.5 + 2]), np.median([0.5 + 0.5, 1 + 0.5]), np.median([0.5 + 0.4, 1 + 0.6])])
    assert choose_iterations([2.0, 1.0, 1.5]) == 2
    assert choose_iterations([1.0, 1.0, 0.5, 0.5]) == 3                 # a tie: fewer iterations


@pytest.mark.parametrize("text, problem", [
    ('{"iterations": 0}', "positive integer"), ('{"iterations": "3"}', "positive integer"),
    ('{"curve": []}', "positive integer"), ('{"iterations": 2', "line 1"), ('[3]', "positive integer"),
])
def test_a_bad_closed_loop_file_is_named(tmp_path, text, problem):
    f = tmp_path / "c.json"
    f.write_text(text)
    with pytest.raises(ValueError, match=problem) as err:
        read_iterations(f)
    assert str(f) in str(err.value)
    f.write_text('{"iterations": 2, "curve": []}')
    assert read_iterations(f) == 2


def test_the_closed_loop_on_held_out_pairs(tmp_path, data_dir):
    """A model trained on a store is looped on its validation split only; on pairs of another
    seed, every pair is held out; the curve starts from the pairs' own pose changes (k = 0, from
    the stored deltas); a store of other pose-change scales is refused."""
    from sixdof.synth import PairSpec, open_pairs, synthesize
    from sixdof.training import train_model

    mesh = data_dir / "objects/lego/model.ply"
    spec = PairSpec(crop_px=32, dt_m=0.02)
    synthesize(tmp_path / "a.zarr", "lego", mesh, 0.12, 64, spec, seed=0, processes=1, chunk_pairs=32)
    synthesize(tmp_path / "b.zarr", "lego", mesh, 0.12, 32, spec, seed=1, processes=1, chunk_pairs=32)
    torch.set_num_threads(1)
    train_model([tmp_path / "a.zarr"], tmp_path / "m", {"architecture": "garon2018", "width": 0.125}, epochs=1,
                batch_size=16, val_fraction=0.25, seed=2, device="cpu")
    res = run_closed_loop(tmp_path / "m", tmp_path / "a.zarr", mesh, 0.12, max_iterations=2, n_pairs=100)
    assert res["pairs"] == 16 and [c["k"] for c in res["curve"]] == [0, 1, 2] and res["iterations"] in (1, 2)
    held = np.nonzero(validation_mask(64, 2, 0, 0.25))[0]
    delta = open_pairs(tmp_path / "a.zarr")["delta"][held]
    assert np.isclose(res["curve"][0]["median_mm"], np.median(1000 * np.linalg.norm(delta[:, :3], axis=1)), rtol=1e-4)
    assert np.isclose(res["curve"][0]["median_deg"], np.median(np.degrees(np.linalg.norm(delta[:, 3:], axis=1))),
                      rtol=1e-3)
    assert all(np.isfinite(c["score"]) for c in res["curve"])
    # the tracker's pose samples: K starts about the estimate, the mean of their results; with
    # zero offsets the K starts are one pose, so the curve is the single prediction's (pair i's
    # starts must meet pair i's observation)
    same = run_closed_loop(tmp_path / "m", tmp_path / "a.zarr", mesh, 0.12, 2, n_pairs=100,
                           pose_samples={"count": 4, "mm": 0.0, "deg": 0.0})
    assert same["pose_samples"] == 4 and res["pose_samples"] == 1
    for a, b in zip(same["curve"], res["curve"]):
        # (float32 network outputs differ in the last bits between batch sizes)
        assert np.isclose(a["median_mm"], b["median_mm"], atol=0.01) and np.isclose(a["median_deg"], b["median_deg"], atol=0.01)
    spread = run_closed_loop(tmp_path / "m", tmp_path / "a.zarr", mesh, 0.12, 2, n_pairs=100,
                             pose_samples={"count": 4, "mm": 5.0, "deg": 5.0})
    assert spread["curve"][0] == res["curve"][0] and spread["curve"][1]["median_mm"] != res["curve"][1]["median_mm"]
    checked = run_closed_loop(tmp_path / "m", tmp_path / "a.zarr", mesh, 0.12, 2, n_pairs=100,
                              depth_check={"enabled": True, "truncation_mm": 20.0})
    assert checked["depth_check_mm"] == 20.0 and res["depth_check_mm"] is None
    assert checked["curve"][0] == res["curve"][0] and checked["iterations"] in (1, 2)
    assert run_closed_loop(tmp_path / "m", tmp_path / "b.zarr", mesh, 0.12, 1, n_pairs=100)["pairs"] == 32
    synthesize(tmp_path / "c.zarr", "lego", mesh, 0.12, 8, PairSpec(crop_px=32, dt_m=0.03), seed=0, processes=1,
               chunk_pairs=8)
    with pytest.raises(ValueError, match="not the ones"):
        run_closed_loop(tmp_path / "m", tmp_path / "c.zarr", mesh, 0.12, 1)
    json.dumps(res)  # the job writes it as JSON
