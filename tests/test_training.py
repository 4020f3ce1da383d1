"""Training: a tiny run learns, resumption ends as an uninterrupted run, saved models, the plan."""
import json

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from sixdof.plan import HAND_BANK, closed_loop_dataset, dataset_name, model_plan, parse_dataset_name
from sixdof.synth import PairSpec, synthesize
from sixdof.training import OUTPUTS, PairData, _evaluate, learning_rate, load_model, output_correlations, train_model

NET = {"architecture": "garon2018", "width": 0.125}


@pytest.fixture(scope="module")
def store(tmp_path_factory, data_dir):
    path = tmp_path_factory.mktemp("pairs") / "lego.zarr"
    aug = {**PairSpec().augment, "hand": 0.0, "background": 0.0, "dropout": 0.0, "blur": 0.0}
    synthesize(path, "lego", data_dir / "objects/lego/model.ply", 0.12, 256, PairSpec(crop_px=32, dt_m=0.02, augment=aug),
               seed=1, processes=2, chunk_pairs=32)
    return path


def train(store, out, **kw):
    torch.set_num_threads(1)
    args = dict(epochs=3, batch_size=16, lr=1e-3, val_fraction=0.2, seed=5, device="cpu")
    args.update(kw)
    return train_model([store], out, NET, **args)


def test_tiny_training_lowers_the_validation_loss(store, tmp_path):
    summary = train(store, tmp_path / "m", epochs=6)
    h = summary["history"]
    assert summary["best_val_loss"] < 0.95 * h[0]["val_loss"] and h[-1]["train_loss"] < 0.8 * h[0]["train_loss"]
    assert summary["best_val_loss"] == min(x["val_loss"] for x in h)
    # the saved weights are the best epoch's: evaluating them again gives its validation loss
    data = PairData([store], 0.2, 5)
    net, meta = load_model(tmp_path / "m")
    val, corr = _evaluate(net, data, data.mean, data.std, "cpu", 16)
    assert val == pytest.approx(summary["best_val_loss"], rel=1e-5)
    assert corr == pytest.approx(summary["val_correlation"]) and sorted(corr) == sorted(OUTPUTS)
    assert meta["training"]["val_correlation"] == summary["val_correlation"]
    assert meta["training"]["samples_seen"] == sum(x["pairs"] for x in h) and len(meta["training"]["config_hash"]) > 8
    # the learning rate decayed over the run (cosine schedule)
    assert h[-1]["lr_end"] < 0.05 * 1e-3 < h[0]["lr_end"]
    assert summary["n_val"] == round(0.2 * 256) and summary["n_train"] == 256 - summary["n_val"]
    assert meta["objects"] == ["lego"] and meta["dt_m"] == 0.02 and meta["crop_px"] == 32
    assert meta["network"]["input_px"] == 32 and len(meta["mean"]) == 8
    assert not net.training


def test_fine_tuning_starts_from_the_pretrained_model(store, tmp_path):
    train(store, tmp_path / "base", epochs=4)
    scratch = train(store, tmp_path / "scratch", epochs=1)
    tuned = train(store, tmp_path / "tuned", epochs=1, init_model=tmp_path / "base", lr=1e-4)
    assert tuned["history"][0]["val_loss"] < scratch["history"][0]["val_loss"]
    _, meta = load_model(tmp_path / "tuned")
    _, base = load_model(tmp_path / "base")
    assert meta["training"]["init"]["config_hash"] == base["training"]["config_hash"]
    assert meta["mean"] == base["mean"]                           # the inputs the pretrained model learnt on
    with pytest.raises(ValueError, match="network"):
        train_model([store], tmp_path / "wide", {"architecture": "garon2018", "width": 0.25}, epochs=1, batch_size=16,
                    device="cpu", init_model=tmp_path / "base")


def test_learning_rate_schedule():
    total, lr = 1000, 1e-3
    lrs = [learning_rate(k, total, lr) for k in range(total)]
    assert lrs[0] == pytest.approx(lr / 20) and lrs[19] == pytest.approx(lr)          # 2 % warm-up
    assert max(lrs) == pytest.approx(lr) and lrs[-1] == pytest.approx(0.0, abs=1e-12)
    mid = 20 + (total - 21) // 2
    assert lrs[mid] == pytest.approx(lr / 2, rel=0.01)                                 # half-way down
    assert all(a >= b for a, b in zip(lrs[19:], lrs[20:]))
    assert learning_rate(500, total, lr, "constant") == lr
    with pytest.raises(ValueError, match="schedule"):
        learning_rate(0, total, lr, "step")


def test_output_correlations_known_answers(rng):
    y = rng.normal(size=(500, 6))
    p = y.copy()
    p[:, 1] = -3 * y[:, 1] + 2                   # perfectly anti-correlated, any scale or offset
    p[:, 2] = rng.normal(size=500)                # unrelated
    p[:, 3] = 0.0                                 # constant
    c = output_correlations(p, y)
    assert c["tx"] == pytest.approx(1.0) and c["ty"] == pytest.approx(-1.0) and abs(c["tz"]) < 0.15
    assert np.isnan(c["rx"]) and c["rz"] == pytest.approx(np.corrcoef(p[:, 5], y[:, 5])[0, 1])


def test_resumed_run_ends_as_an_uninterrupted_one(store, tmp_path):
    train(store, tmp_path / "full")
    stopped = train(store, tmp_path / "part", checkpoint_dir=tmp_path / "ckpt", stop_after_epoch=0)
    assert stopped["stopped_after_epoch"] == 0 and not (tmp_path / "part").exists()
    resumed = train(store, tmp_path / "part", checkpoint_dir=tmp_path / "ckpt")
    assert [h["epoch"] for h in resumed["history"]] == [0, 1, 2]
    a = load_file(str(tmp_path / "full/model.safetensors"))
    b = load_file(str(tmp_path / "part/model.safetensors"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    # a checkpoint of another configuration is not used
    other = train(store, tmp_path / "other", checkpoint_dir=tmp_path / "ckpt", epochs=1, lr=1e-3)
    assert [h["epoch"] for h in other["history"]] == [0]


def test_bad_model_files_are_named(store, tmp_path):
    train(store, tmp_path / "m", epochs=1)
    meta = json.loads((tmp_path / "m/model.json").read_text())
    with pytest.raises(ValueError, match="model.json: unreadable"):
        load_model(tmp_path / "nothing")
    (tmp_path / "m/model.json").write_text(json.dumps({**meta, "format": "pickle"}))
    with pytest.raises(ValueError, match="format"):
        load_model(tmp_path / "m")
    (tmp_path / "m/model.json").write_text(json.dumps({**meta, "network": {**meta["network"], "width": 0.5}}))
    with pytest.raises(ValueError, match="weights do not match"):
        load_model(tmp_path / "m")
    (tmp_path / "m/model.json").write_text(json.dumps(meta))
    (tmp_path / "m/model.safetensors").write_bytes(b"\x00" * 40)
    with pytest.raises(ValueError, match="model.safetensors: unreadable"):
        load_model(tmp_path / "m")


SYNTH = {"sampler": "paper", "dt_mm": 30, "dr_deg": 20}
TRAIN = {"architecture": "garon2018", "width": 0.25, "lr": 1e-3}
MODELS = {"specific": True, "multi": True, "generic": True, "loo": True,
          "sweep": {"objects": ["a"], "dt_mm": [10, 30], "dr_deg": [15, 25]},
          "garon2017": {"sampler": "uniform2017", "dt_mm": 20, "dr_deg": 10, "width": 1.0, "lr": 0.005}}


def test_a_pretrained_plan_fine_tunes_and_uses_the_generic_model():
    from sixdof.plan import datasets_of, model_dir, trained_models

    synth = {"sampler": "paper", "dt_mm": 30, "dr_deg": 20}
    train_cfg = {"architecture": "garon2018", "width": 0.25, "lr": 1e-3, "finetune_lr": 3e-4, "init": "pretrained",
                 "pretrained": "data/pretrained/generic"}
    models = {"specific": True, "multi": True, "generic": True, "loo": True, "sweep": {}, "garon2017": {"enabled": False}}
    plan = model_plan(models, synth, train_cfg, ["a", "b"], ["x", "y"])
    assert plan["generic"]["use"] == "data/pretrained/generic" and "generic" not in trained_models(plan)
    assert model_dir(plan, "generic") == "data/pretrained/generic" and model_dir(plan, "multi") == "results/models/multi"
    for m in ("specific_a", "specific_b", "multi", "loo_a", "loo_b"):
        assert plan[m]["init"] == "data/pretrained/generic" and plan[m]["lr"] == 3e-4
    # the Table 2 sweep is fine-tuned as the specific model is, each at its own Dt and Dr; the 2017
    # baseline (another network) is trained from random weights at its own learning rate
    swept = model_plan({**models, "sweep": {"objects": ["a"], "dt_mm": [10, 30], "dr_deg": [15, 25]},
                        "garon2017": MODELS["garon2017"]}, synth, train_cfg, ["a", "b"], ["x", "y"])
    for m, (dt, dr) in {"sweep_dt10_dr15_a": (10, 15), "sweep_dt10_dr25_a": (10, 25), "sweep_dt30_dr15_a": (30, 15)}.items():
        assert swept[m]["init"] == "data/pretrained/generic" and swept[m]["lr"] == 3e-4 and swept[m]["objects"] == ["a"]
        assert parse_dataset_name(swept[m]["datasets"][0]) == {"object": "a", "sampler": "paper", "dt_mm": dt, "dr_deg": dr}
        assert swept[m]["max_pairs_per_epoch"] is None
    assert "init" not in swept["garon2017_a"] and swept["garon2017_a"]["lr"] == 0.005
    assert set(datasets_of(plan)) == {dataset_name(o, "paper", 30, 20) for o in "abxy"}
    # the fine-tuned multi-object model trains on the benchmark objects, its cap per object; a
    # leave-one-out model keeps the others
    assert plan["multi"]["objects"] == ["a", "b"] and plan["loo_a"]["objects"] == ["b", "x", "y"]
    assert all(plan[m]["max_pairs_per_epoch"] is None for m in plan)
    capped = model_plan(models, synth, {**train_cfg, "max_pairs_per_epoch": 100}, ["a", "b"], ["x", "y"])
    assert {m: capped[m]["max_pairs_per_epoch"] for m in ("specific_a", "multi", "loo_b", "generic")} == \
        {"specific_a": 100, "multi": 200, "loo_b": 100, "generic": 100}
    assert not any("occluder" in m for m in plan.values())      # no finetune_occluder given: none
    scratch = model_plan(models, synth, {**train_cfg, "init": "scratch"}, ["a", "b"], ["x", "y"])
    assert not any("init" in m or "use" in m for m in scratch.values()) and scratch["multi"]["lr"] == 1e-3
    assert scratch["multi"]["objects"] == ["a", "b", "x", "y"] and scratch["loo_a"]["objects"] == ["b", "x", "y"]
    scratch = model_plan(models, synth, {**train_cfg, "init": "scratch", "max_pairs_per_epoch": 100}, ["a", "b"], ["x", "y"])
    assert all(m["max_pairs_per_epoch"] == 100 for m in scratch.values())     # from scratch: one cap per model
    occ = {"probability": 0.25, "max_fraction": 0.8}
    plan = model_plan(models, synth, {**train_cfg, "finetune_occluder": occ}, ["a", "b"], ["x", "y"])
    assert all(plan[m]["occluder"] == occ for m in ("specific_a", "multi", "loo_b")) and "occluder" not in plan["generic"]
    off = model_plan(models, synth, {**train_cfg, "finetune_occluder": {**occ, "probability": 0}}, ["a", "b"], ["x", "y"])
    assert not any("occluder" in m for m in off.values())
    hands = {"probability": 0.5, "palm_mm": [0, 120]}
    plan = model_plan(models, synth, {**train_cfg, "finetune_hands": hands}, ["a", "b"], ["x", "y"])
    assert all(plan[m]["hands"] == {"bank": HAND_BANK, **hands} for m in ("specific_a", "multi", "loo_b"))
    assert "hands" not in plan["generic"]
    assert not any("hands" in m for m in model_plan(models, synth, {**train_cfg, "finetune_hands": {**hands, "probability": 0}},
                                                    ["a", "b"], ["x", "y"]).values())
    assert not any("hands" in m for m in model_plan(models, synth, {**train_cfg, "init": "scratch", "finetune_hands": hands},
                                                    ["a", "b"], ["x", "y"]).values())
    # train.hands: the models trained from random weights get them, the sweep and the 2017
    # baseline keep the paper's recipe, and fine-tuned models are given finetune_hands only
    models_all = {**models, "sweep": {"objects": ["a"], "dt_mm": [10, 30], "dr_deg": [15, 25]},
                  "garon2017": {"sampler": "uniform2017", "dt_mm": 20, "dr_deg": 10, "width": 1.0, "lr": 0.005}}
    scratch = model_plan(models_all, synth, {**train_cfg, "init": "scratch", "hands": hands}, ["a", "b"], ["x", "y"])
    with_hands = sorted(m for m in scratch if "hands" in scratch[m])
    assert with_hands == ["generic", "loo_a", "loo_b", "multi", "specific_a", "specific_b"]
    assert scratch["generic"]["hands"] == {"bank": HAND_BANK, **hands}
    assert not any("hands" in m for m in model_plan(models, synth, {**train_cfg, "hands": hands},
                                                    ["a", "b"], ["x", "y"]).values())
    # train.occluder: the same models from random weights, none when fine-tuning
    scratch = model_plan(models_all, synth, {**train_cfg, "init": "scratch", "occluder": occ}, ["a", "b"], ["x", "y"])
    assert sorted(m for m in scratch if "occluder" in scratch[m]) == with_hands
    assert scratch["generic"]["occluder"] == occ
    assert not any("occluder" in m for m in model_plan(models, synth, {**train_cfg, "occluder": occ},
                                                       ["a", "b"], ["x", "y"]).values())
    assert not any("occluder" in m for m in model_plan(models, synth, {**train_cfg, "init": "scratch",
                                                                       "occluder": {**occ, "probability": 0}},
                                                       ["a", "b"], ["x", "y"]).values())


def test_the_2017_baseline_is_fine_tuned_from_its_own_pretrained_model_when_given_one():
    from sixdof.plan import tracker_plan

    synth = {"sampler": "paper", "dt_mm": 30, "dr_deg": 20}
    hands = {"probability": 0.75, "palm_mm": [0, 120]}
    train_cfg = {"architecture": "garon2018", "width": 0.25, "lr": 1e-3, "finetune_lr": 3e-4, "init": "pretrained",
                 "pretrained": "data/pretrained/generic", "finetune_hands": hands}
    g17 = {**MODELS["garon2017"], "pretrained": "data/pretrained/garon2017"}
    models = {"specific": True, "multi": False, "generic": True, "loo": False, "sweep": {}, "garon2017": g17}
    plan = model_plan(models, synth, train_cfg, ["a", "b"], ["x", "y"])
    for o in "ab":
        m = plan[f"garon2017_{o}"]
        # the specific model's recipe (start, rate, hands), the 2017 network and sampler
        assert m["init"] == "data/pretrained/garon2017" and m["lr"] == 3e-4 and m["hands"] == {"bank": HAND_BANK, **hands}
        assert m["network"] == {"architecture": "garon2017", "width": 1.0} and m["objects"] == [o]
        assert m["datasets"] == [dataset_name(o, "uniform2017", 20, 10)]
        assert {k: v for k, v in m.items() if k not in ("init", "datasets", "network", "objects", "role")} == \
            {k: v for k, v in plan[f"specific_{o}"].items() if k not in ("init", "datasets", "network", "objects", "role")}
    # no pretrained 2017 model, or training from scratch: random weights at its own rate, no hands
    for cfg_models, cfg_train in (({**models, "garon2017": MODELS["garon2017"]}, train_cfg),
                                  (models, {**train_cfg, "init": "scratch"})):
        m = model_plan(cfg_models, synth, cfg_train, ["a", "b"], ["x", "y"])["garon2017_a"]
        assert "init" not in m and "hands" not in m and m["lr"] == 0.005
    # the pretrained start itself: the others only, the 2017 network and sampler, from random
    # weights; never a tracker of the tables
    pre = model_plan({**models, "specific": False, "generic": False, "garon2017": {**g17, "enabled": False, "generic": True}},
                     synth, {**train_cfg, "init": "scratch"}, ["a", "b"], ["x", "y"])
    assert list(pre) == ["garon2017_generic"]
    assert pre["garon2017_generic"]["datasets"] == [dataset_name(o, "uniform2017", 20, 10) for o in "xy"]
    assert pre["garon2017_generic"]["lr"] == 0.005 and "init" not in pre["garon2017_generic"]
    ev = {"tan2015": {"enabled": False}, "icp": {"enabled": False}, "custom": {}, "external": {}, "sanity": []}
    assert "garon2017_generic" not in json.dumps(tracker_plan(ev, pre, ["a", "b"]))


def test_the_occluder_enters_the_training_hash_only_when_used():
    from sixdof.hashing import config_hash
    from sixdof.training import training_config

    args = (["s.zarr"], [{"object": "a"}], {"architecture": "garon2018"}, 3, 64, 1e-3, 1e-6, 0.1, 0, None, "cosine")
    base = training_config(*args)
    assert "occluder" not in base and config_hash(training_config(*args, {"probability": 0.0, "max_fraction": 0.8})) == config_hash(base)
    used = training_config(*args, {"probability": 0.25, "max_fraction": 0.8})
    assert used["occluder"] == {"probability": 0.25, "max_fraction": 0.8} and config_hash(used) != config_hash(base)
    hands = {"bank": "h.npz", "probability": 0.5, "palm_mm": [0, 120]}
    assert config_hash(training_config(*args, None, {**hands, "probability": 0.0})) == config_hash(base)
    with_hands = training_config(*args, None, hands)
    assert with_hands["hands"] == hands and config_hash(with_hands) not in (config_hash(base), config_hash(used))


def test_fine_tuning_with_holding_hands_runs_and_is_recorded(store, tmp_path):
    from sixdof.synth import hand_sprite_bank

    net = {"architecture": "garon2018", "width": 0.25}
    from sixdof.render import get_renderer

    hand_sprite_bank(tmp_path / "hands.npz", 32, seed=0, renderer=get_renderer())
    train_model([store], tmp_path / "pre", net, epochs=1, batch_size=16, seed=0)
    hands = {"bank": str(tmp_path / "hands.npz"), "probability": 1.0, "palm_mm": [0, 120]}
    s = train_model([store], tmp_path / "ft", net, epochs=1, batch_size=16, seed=0, init_model=tmp_path / "pre", hands=hands)
    plain = train_model([store], tmp_path / "ft0", net, epochs=1, batch_size=16, seed=0, init_model=tmp_path / "pre")
    _, meta = load_model(tmp_path / "ft")
    assert meta["training"]["hands"] == hands and s["config_hash"] != plain["config_hash"]
    assert s["history"][0]["train_loss"] != plain["history"][0]["train_loss"]     # the inputs did change


def test_fine_tuning_with_the_occluder_runs_and_is_recorded(store, tmp_path):
    net = {"architecture": "garon2018", "width": 0.25}
    train_model([store], tmp_path / "pre", net, epochs=1, batch_size=16, seed=0)
    occ = {"probability": 1.0, "max_fraction": 0.8}
    s = train_model([store], tmp_path / "ft", net, epochs=1, batch_size=16, seed=0, init_model=tmp_path / "pre",
                    occluder=occ)
    plain = train_model([store], tmp_path / "ft0", net, epochs=1, batch_size=16, seed=0, init_model=tmp_path / "pre")
    _, meta = load_model(tmp_path / "ft")
    assert meta["training"]["occluder"] == occ and s["config_hash"] != plain["config_hash"]
    assert s["history"][0]["train_loss"] != plain["history"][0]["train_loss"]     # the inputs did change
    assert s["best_val_loss"] == pytest.approx(s["history"][s["best_epoch"]]["val_loss"])


def test_model_plan_and_what_a_new_object_changes():
    plan = model_plan(MODELS, SYNTH, TRAIN, ["a", "b"], ["x", "y"])
    assert sorted(plan) == ["garon2017_a", "garon2017_b", "generic", "loo_a", "loo_b", "multi", "specific_a", "specific_b",
                            "sweep_dt10_dr15_a", "sweep_dt10_dr25_a", "sweep_dt30_dr15_a"]
    assert plan["loo_a"]["datasets"] == [dataset_name(o, "paper", 30, 20) for o in ("b", "x", "y")]
    assert plan["generic"]["objects"] == ["x", "y"] and plan["garon2017_a"]["network"]["architecture"] == "garon2017"
    assert parse_dataset_name(plan["garon2017_b"]["datasets"][0]) == {"object": "b", "sampler": "uniform2017", "dt_mm": 20, "dr_deg": 10}
    # a new "other" object changes the training sets of multi, generic and every leave-one-out model only
    more = model_plan(MODELS, SYNTH, TRAIN, ["a", "b"], ["x", "y", "z"])
    changed = sorted(m for m in plan if plan[m]["datasets"] != more[m]["datasets"])
    assert changed == ["generic", "loo_a", "loo_b", "multi"]
    with pytest.raises(ValueError, match="sweep.objects"):
        model_plan({**MODELS, "sweep": {"objects": ["q"], "dt_mm": [10], "dr_deg": [15]}}, SYNTH, TRAIN, ["a"], [])


def test_a_closed_loop_scores_a_used_model_on_the_pairs_it_was_trained_on(tmp_path):
    """closed_loop_dataset: a trained model's first dataset setting, for the object looped on; a
    model used as it is (the pretrained generic) takes its sampler, Dt and Dr from its model.json,
    whatever the run's own synth setting is."""
    trained = {"datasets": [dataset_name("dog", "paper", 30, 15)]}
    assert closed_loop_dataset(trained, "lego") == dataset_name("lego", "paper", 30, 15)
    (tmp_path / "model.json").write_text(json.dumps({"sampler": "paper", "dt_m": 0.03, "dr_deg": 20.0}))
    used = {"use": str(tmp_path), "datasets": [dataset_name("dog", "paper", 30, 15)]}
    assert closed_loop_dataset(used, "lego") == dataset_name("lego", "paper", 30, 20)
