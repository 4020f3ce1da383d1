"""Table 3 from per-frame rows, recomputed independently."""
import zlib

import numpy as np
import pandas as pd

from sixdof.geometry import pose_from_rotvec
from sixdof.protocols import run_protocol
from sixdof.tables import frame_scores, render_table, table3
from sixdof.trackers import GroundTruthTracker, StaticTracker
from test_tracking import frames

SEQS = [("stability_near_1", "stability", {"kind": "near"}), ("occlusion_h_30", "occlusion", {"occlusion_percent": 30}),
        ("occlusion_v_30", "occlusion", {"occlusion_percent": 30}), ("interaction_full", "interaction", {"motion": "full"}),
        ("interaction_hard", "interaction", {"motion": "hard"})]


def gt_of(name, n=45):
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    step = {"stability": 0.0}.get(name.split("_")[0], 1.0)
    speed = 4.0 if "hard" in name else 2.0
    return np.stack([pose_from_rotvec([0, np.deg2rad(step * speed * i), 0], [0.001 * step * speed * i * (1 + 0.2 * rng.random()), 0, 0.8])
                     for i in range(n)])


def run_all(tracker_cls):
    rows, raw = [], {}
    for name, scenario, params in SEQS:
        gt = gt_of(name)
        valid = np.ones(len(gt), bool)
        protocol = {"stability": "no_reset"}.get(scenario, "failures" if params.get("motion") == "hard" else "reset")
        res = run_protocol(tracker_cls(), frames(len(gt)), gt, valid, protocol)
        raw[name] = (res, gt)
        df = frame_scores(res, gt, valid, scenario, params)
        df["tracker"], df["scenario"], df["sequence"] = tracker_cls.name, scenario, name
        rows.append(df)
    return pd.concat(rows, ignore_index=True), raw


def test_ground_truth_tracker_table_is_zero_and_static_matches_a_direct_recount():
    rows_gt, _ = run_all(GroundTruthTracker)
    rows_st, raw = run_all(StaticTracker)
    t = table3(pd.concat([rows_gt, rows_st], ignore_index=True)).set_index("tracker")
    gt_row = t.loc["ground_truth"]
    finite = gt_row.drop("failures").astype(float)
    assert np.nanmax(np.abs(finite.to_numpy())) < 1e-6 and gt_row["failures"] == 0
    # occlusion 30 %: the median over every non-reset frame of h_30 and v_30, pooled
    errs = []
    for name in ("occlusion_h_30", "occlusion_v_30"):
        res, gt = raw[name]
        keep = ~res["reset"]
        errs += list(1000 * np.linalg.norm(res["pose"][keep, :3, 3] - gt[keep, :3, 3], axis=1))
    assert np.isclose(t.loc["static", "occlusion_mm_30"], np.median(errs))
    # a static tracker does not jitter; the free-hard sequence counts its failures
    assert t.loc["static", "stability_mm_near"] == 0
    res, _ = raw["interaction_hard"]
    assert t.loc["static", "failures"] == res["failure"].sum() > 0
    # interaction: speed 2 mm/frame falls in the first translation bin
    assert np.isfinite(t.loc["static", "interaction_mm_(0,12.5]"]) and np.isnan(t.loc["static", "interaction_mm_(12.5,25]"])
    out = render_table(t.reset_index(), "Table 3")
    assert "static" in out["md"] and r"\toprule" in out["tex"] and out["csv"].startswith("tracker,")


def test_a_run_without_some_scenarios_gives_nan_cells():
    rows, _ = run_all(StaticTracker)
    only = rows[rows.scenario == "interaction"].dropna(axis=1, how="all")
    t = table3(only).iloc[0]
    assert np.isnan(t["stability_mm_near"]) and np.isnan(t["occlusion_deg_45"])
    assert np.isfinite(t["interaction_mm_(0,12.5]"]) and t["failures"] > 0


def test_failures_are_summed_over_objects_whose_sequences_share_a_name():
    """Every object has an ``interaction_hard``: the failure column counts each (object, sequence)."""
    parts, counts = [], []
    for obj, speed in (("dog", 4.0), ("lego", 6.0)):
        gt = np.stack([pose_from_rotvec([0, np.deg2rad(speed * i), 0], [0.001 * speed * i, 0, 0.8]) for i in range(60)])
        valid = np.ones(len(gt), bool)
        res = run_protocol(StaticTracker(), frames(len(gt)), gt, valid, "failures")
        counts.append(int(res["failure"].sum()))
        df = frame_scores(res, gt, valid, "interaction", {"motion": "hard"})
        df["tracker"], df["scenario"], df["sequence"], df["object"] = "static", "interaction", "interaction_hard", obj
        parts.append(df)
    assert min(counts) > 0 and counts[0] != counts[1]
    t = table3(pd.concat(parts, ignore_index=True)).iloc[0]
    assert t["failures"] == sum(counts)


def test_speed_bins_no_frame_reaches_say_so_and_the_speed_line_is_computed():
    from sixdof.tables import render_table3, speed_distribution

    rows, _ = run_all(StaticTracker)
    rows["object"] = "lego"
    speeds = speed_distribution(rows)
    full = rows[(rows.scenario == "interaction") & (rows.motion == "full")]
    row = speeds.set_index("motion").loc["full"]
    assert row["frames"] == len(full) and np.isclose(row["mm_max"], full["speed_mm"].max())
    assert np.isclose(row["deg_median"], np.median(full["speed_deg"]))
    out = render_table3(table3(rows), speeds=speeds)
    top = full["speed_deg"].max()
    # every bin above the fastest binned rotation says why it is empty; the CSV keeps it empty
    assert out["md"].count(f"none: fastest rotation {top:.1f} deg/frame") == 3
    assert "none: fastest" not in out["csv"]
    assert "Ground-truth speed of the scored interaction frames, full: median" in out["md"]
    assert "<td>none: fastest rotation" in out["html"]
