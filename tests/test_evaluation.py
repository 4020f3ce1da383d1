"""The evaluation plan, release prediction files in and out, Table 2 and the sanity checks."""
import numpy as np
import pandas as pd
import pytest

from sixdof.exchange import ExchangeFormatError, write_pose_csv
from sixdof.geometry import opencv_to_opengl
from sixdof.plan import model_plan, tracker_plan
from sixdof.predictions import import_release_predictions
from sixdof.protocols import count_failures, run_protocol
from sixdof.tables import check_sanity, table2, table3
from sixdof.trackers import StaticTracker
from test_tables import run_all
from test_tracking import frames, moving_gt

MODELS = {"specific": True, "multi": True, "generic": True, "loo": True,
          "sweep": {"objects": ["a"], "dt_mm": [10, 30], "dr_deg": [15, 25]},
          "garon2017": {"enabled": True, "sampler": "uniform2017", "dt_mm": 20, "dr_deg": 10, "width": 1.0, "lr": 0.005}}
SYNTH = {"sampler": "paper", "dt_mm": 30, "dr_deg": 20}
TRAIN = {"architecture": "garon2018", "width": 1.0, "lr": 1e-3}
EVAL = {"tan2015": {"enabled": True}, "icp": {"enabled": True}, "custom": {}, "external": {}, "sanity": True,
        "failure": {"t_mm": 30, "r_deg": 20, "frames": 7}}


def test_tracker_plan_pairs_each_object_with_its_model():
    plan = tracker_plan(EVAL, model_plan(MODELS, SYNTH, TRAIN, ["a", "b"], ["x"]), ["a", "b"])
    assert plan["specific"]["models"] == {"a": "specific_a", "b": "specific_b"}
    assert plan["loo"]["models"] == {"a": "loo_a", "b": "loo_b"}            # never saw the tracked object
    assert plan["generic"]["models"] == {"a": "generic", "b": "generic"}
    assert plan["garon2017"]["models"]["b"] == "garon2017_b"
    sweeps = {n: e["setting"] for n, e in plan.items() if e["table"] == "table2"}
    assert sweeps == {"sweep_dt10_dr15": [10, 15], "sweep_dt10_dr25": [10, 25], "sweep_dt30_dr15": [30, 15]}
    assert plan["sweep_dt30_dr15"]["objects"] == ["a"]
    assert {plan[n]["kind"] for n in ("tan2015", "icp", "static", "ground_truth")} == {"tan2015", "icp", "static",
                                                                                    "ground_truth"}
    with_user = tracker_plan({**EVAL, "custom": {"mine": {"class": "pkg.mod:Cls"}}, "external": {"theirs": "/x"}},
                             model_plan(MODELS, SYNTH, TRAIN, ["a", "b"], ["x"]), ["a", "b"])
    assert with_user["mine"]["table"] == "table3" and with_user["theirs"]["folder"] == "/x"
    with pytest.raises(ValueError, match="both"):
        tracker_plan({**EVAL, "custom": {"q": {"class": "m:C"}}, "external": {"q": "/x"}}, {}, ["a"])


class _Seq:
    """What import_release_predictions reads of a sequence store."""

    def __init__(self, gt, valid):
        self.poses, self.valid, self.path = gt, valid, "seq"

    def __len__(self):
        return len(self.poses)


def test_release_csv_round_trip_recovers_resets_and_failures(tmp_path):
    n = 60
    gt = moving_gt(n, step_mm=5.0, step_deg=0.0)
    valid = np.ones(n, bool)
    valid[40:42] = False
    ours = run_protocol(StaticTracker(), frames(n), gt, valid, "failures")
    write_pose_csv(tmp_path / "prediction_pose.csv", opencv_to_opengl(ours["pose"]))
    back = import_release_predictions(tmp_path / "prediction_pose.csv", _Seq(gt, valid), EVAL)
    assert np.allclose(back["pose"], ours["pose"], atol=1e-12)
    assert np.array_equal(back["reset"], ours["reset"]) and np.array_equal(back["failure"], ours["failure"])
    assert ours["failure"].sum() >= 3
    # a direct count: failures are the starts of runs of more than 7 lost frames
    assert count_failures(ours["pose"], gt, valid, ours["reset"]).sum() == ours["failure"].sum()


def test_bad_prediction_files_name_the_file(tmp_path):
    gt = moving_gt(10)
    seq = _Seq(gt, np.ones(10, bool))
    write_pose_csv(tmp_path / "short.csv", gt[:9])
    with pytest.raises(ExchangeFormatError, match="short.csv.*9 poses"):
        import_release_predictions(tmp_path / "short.csv", seq, EVAL)
    bad = gt.copy()
    bad[3, :3, :3] *= 2.0
    write_pose_csv(tmp_path / "scaled.csv", bad)
    with pytest.raises(ExchangeFormatError, match="scaled.csv.*rigid"):
        import_release_predictions(tmp_path / "scaled.csv", seq, EVAL)
    (tmp_path / "text.csv").write_text("T00,T01\nabc,1\n")
    with pytest.raises(ExchangeFormatError, match="text.csv"):
        import_release_predictions(tmp_path / "text.csv", seq, EVAL)


def test_table2_takes_translation_for_dt_and_rotation_for_dr():
    rows, _ = run_all(StaticTracker)
    parts = []
    for name, scale in (("sweep_dt10_dr15", 1.0), ("sweep_dt30_dr15", 2.0), ("sweep_dt10_dr25", 3.0)):
        r = rows.copy()
        r["tracker"], r["mm"], r["deg"] = name, r["mm"] * scale, r["deg"] * scale * 10
        parts.append(r)
    t2 = table2(pd.concat(parts, ignore_index=True), {"sweep_dt10_dr15": [10, 15], "sweep_dt30_dr15": [30, 15],
                                                       "sweep_dt10_dr25": [10, 25]})
    a, b = t2[t2.part == "a"].set_index("value"), t2[t2.part == "b"].set_index("value")
    assert list(a.index) == [10, 30] and list(b.index) == [15, 25]
    base = table3(rows).iloc[0]  # the unscaled scores
    assert np.isclose(a.loc[30, "occlusion_30"], 2.0 * base["occlusion_mm_30"])
    assert np.isclose(b.loc[25, "occlusion_30"], 30.0 * base["occlusion_deg_30"])
    assert np.isclose(b.loc[15, "occlusion_30"], 10.0 * base["occlusion_deg_30"])


def test_sanity_check_catches_a_broken_score():
    rows, _ = run_all(StaticTracker)
    gt_rows = rows.copy()
    gt_rows["tracker"], gt_rows["mm"], gt_rows["deg"] = "ground_truth", 0.0, 0.0
    gt_rows["failures"] = 0
    check_sanity(table3(pd.concat([rows, gt_rows], ignore_index=True)))
    gt_rows.loc[gt_rows.scenario == "occlusion", "mm"] = 0.5
    with pytest.raises(ValueError, match="ground_truth"):
        check_sanity(table3(pd.concat([rows, gt_rows], ignore_index=True)))


def test_a_tracker_depends_only_on_its_own_settings():
    from sixdof.plan import tracker_settings

    cfg = {**EVAL, "reset_every": 15, "iterations": 3, "device": "auto", "icp": {"enabled": True, "n_iter": 10},
           "tan2015": {"enabled": True, "n_trees": 40}, "pose_samples": {"count": 1, "mm": 3.0, "deg": 3.0},
           "depth_check": {"enabled": False, "truncation_mm": 20.0, "table2": False}}
    other = {**cfg, "external": {"theirs": "/x"}, "tan2015": {"enabled": True, "n_trees": 80}, "iterations": 2}
    icp = {"kind": "icp"}
    assert tracker_settings(icp, cfg) == tracker_settings(icp, other)
    assert tracker_settings({"kind": "deep", "table": "table3"}, cfg) != tracker_settings({"kind": "deep", "table": "table3"}, other)
    assert tracker_settings({"kind": "static"}, cfg) == {"reset_every": 15, "failure": EVAL["failure"]}
    sampled = {**cfg, "pose_samples": {"count": 4, "mm": 3.0, "deg": 3.0}}
    assert tracker_settings({"kind": "deep", "table": "table3"}, cfg) != tracker_settings({"kind": "deep", "table": "table3"}, sampled)
    assert tracker_settings(icp, cfg) == tracker_settings(icp, sampled)
    checked = {**cfg, "depth_check": {"enabled": True, "truncation_mm": 20.0, "table2": False}}
    deep3, deep2 = {"kind": "deep", "table": "table3"}, {"kind": "deep", "table": "table2"}
    assert tracker_settings(deep3, cfg) != tracker_settings(deep3, checked)
    assert tracker_settings(icp, cfg) == tracker_settings(icp, checked)
    # the Table 2 sweep runs the network's own loop unless depth_check.table2
    assert tracker_settings(deep3, checked)["depth_check"]["enabled"]
    assert not tracker_settings(deep2, checked)["depth_check"]["enabled"]
    assert tracker_settings(deep2, checked) == tracker_settings(deep2, cfg)
    both = {**cfg, "depth_check": {"enabled": True, "truncation_mm": 20.0, "table2": True}}
    assert tracker_settings(deep2, both)["depth_check"] == {"enabled": True, "truncation_mm": 20.0}
