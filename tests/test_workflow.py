"""The real DAG: lint, dry runs at both scales, a run of the tiny config, bad config."""
import json
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import run_snakemake


def job_counts(stdout: str) -> dict:
    table = stdout[stdout.index("Job stats:"):]
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", table, re.M)}


def test_lint_is_clean():
    proc = run_snakemake(["--lint"])
    assert "Congratulations" in proc.stdout + proc.stderr


def test_dry_run_default_and_paper(workdir):
    default = job_counts(run_snakemake(["-n", "--quiet", "rules"], cwd=workdir).stdout)
    paper = job_counts(run_snakemake(["-n", "--quiet", "rules", "--configfile", "config/paper.yaml"],
                                     cwd=workdir).stdout)
    assert default["prepare_object"] == 9
    assert paper["prepare_object"] == 44  # 11 benchmark + 33 other objects
    # the simulator: one job for the rig's 7 calibration sessions (4 pivot corners, checkerboard,
    # depth target, empty rig), one per object for its 28 (objcal + 27 sequences); every session
    # but the empty rig's is ingested, in the same batches; one ground-truth job per object
    for rule, n_default, n_paper in [("simulate_calibration_sessions", 1, 1), ("simulate_object_sessions", 3, 11),
                                     ("ingest_calibration_sessions", 1, 1), ("ingest_object_sessions", 3, 11),
                                     ("ground_truth_object", 3, 11), ("package_object", 3, 11)]:
        assert (default[rule], paper[rule]) == (n_default, n_paper), rule
    assert default["object_calibration"] == 3 and default["accuracy_report"] == 1
    # training: 9 objects at the default setting, 3 sweep settings of dragon, 3 baseline sets;
    # 3 specific + multi + 3 leave-one-out (fine-tuned) + 3 sweep + 3 Garon & Lalonde 2017 models;
    # generic is the committed pretrained model (train.init: pretrained), not trained by the run
    assert default["synthesize"] == 9 + 3 + 3 and default["train_model"] == 3 + 1 + 3 + 3 + 3
    assert default["models_report"] == 1
    # the Tan et al. 2015 forests: one per benchmark object, trained by their own rule
    assert default["train_forest"] == 3 and paper["train_forest"] == 11
    # tracking: one job per (tracker, object): 7 Table 3 trackers and 2 sanity ones on 3 objects,
    # 3 sweep trackers on dragon; each job scores its own predictions (no separate scoring job)
    assert default["track"] == 9 * 3 + 3 and "score_tracker" not in default
    assert paper["track"] == 9 * 11 + 9 * 11 and "score_tracker" not in paper
    # the paper: 44 objects, 11 x 9 sweep settings (Dt and Dr one at a time), 11 baseline sets
    assert paper["synthesize"] == 44 + 99 + 11 and paper["train_model"] == 11 + 1 + 1 + 11 + 99 + 11


@pytest.mark.workflow
def test_tiny_run_and_rerun(workdir):
    proc = run_snakemake(["objects", "--cores", "2", "--configfile", "config/tiny.yaml", "--verbose"], cwd=workdir)
    # the workflow profile (profiles/default) is read by a plain `snakemake` run: its job-rate
    # limit, which sets how often Snakemake re-runs its scheduler (README, "Set-up")
    import yaml
    from snakemake.settings.types import MaxJobsPerTimespan

    limit = MaxJobsPerTimespan.parse_choice(
        yaml.safe_load((workdir / "profiles/default/config.yaml").read_text())["max-jobs-per-timespan"])
    assert (f"Submitting maximum {limit.max_jobs} job(s) over {limit.timespan} second(s)"
            in proc.stdout + proc.stderr)
    info = json.loads((workdir / "results/objects/models_info.json").read_text())
    assert sorted(info) == ["lego", "lmo_ape"]
    assert (workdir / "logs/objects/lego.log").read_text().count("diameter") == 1
    assert (workdir / "benchmarks/objects/lego.tsv").is_file()
    again = run_snakemake(["objects", "-n", "--configfile", "config/tiny.yaml"], cwd=workdir)
    assert "Nothing to be done" in again.stdout + again.stderr
    # rerun one stage on demand
    forced = run_snakemake(["objects", "-n", "--quiet", "rules", "--configfile", "config/tiny.yaml",
                            "--forcerun", "prepare_object"], cwd=workdir)
    assert job_counts(forced.stdout)["prepare_object"] == 2


def test_bad_config_is_rejected(workdir):
    (workdir / "bad.yaml").write_text("objects:\n  benchmark: [Not_An_Id]\n")
    proc = run_snakemake(["-n", "--configfile", "bad.yaml"], cwd=workdir, check=False)
    assert proc.returncode != 0
    assert "Not_An_Id" in proc.stdout + proc.stderr
    (workdir / "bad.yaml").write_text("objects:\n  benchmark: [nosuchobject]\n")
    proc = run_snakemake(["-n", "--configfile", "bad.yaml"], cwd=workdir, check=False)
    assert proc.returncode != 0 and "nosuchobject" in proc.stdout + proc.stderr
    (workdir / "bad.yaml").write_text("typo_key: 1\n")
    proc = run_snakemake(["-n", "--configfile", "bad.yaml"], cwd=workdir, check=False)
    assert proc.returncode != 0 and "typo_key" in proc.stdout + proc.stderr


@pytest.mark.workflow
def test_tiny_capture_chain(tiny_run):
    """simulate -> ingest -> calibration -> ground truth -> accuracy report, on the tiny config."""
    workdir = tiny_run
    raw = workdir / "resources/raw"
    sessions = sorted(p.name for p in raw.iterdir())
    assert len(sessions) == 7 + 28 and "lego-interaction_hard" in sessions
    assert (raw / "lego-occlusion_h_75/kinect/depth/000000.png").is_file()
    assert (workdir / "resources/truth/lego-occlusion_h_75/truth.json").is_file()
    assert (workdir / "results/simulate/contact_sheets/calib_checkerboard.png").is_file()
    # the simulator's, the ingest's, the ground truth's and the packaging's jobs are batches: the
    # rig's calibration sessions, and each object's sessions
    for stage in ("simulate", "ingest"):
        assert (workdir / f"benchmarks/{stage}/calibration.tsv").is_file(), stage
    for stage in ("simulate", "ingest", "ground_truth", "package"):
        assert (workdir / f"benchmarks/{stage}/lego.tsv").is_file(), stage
    package_log = (workdir / "logs/package/lego.log").read_text()
    assert all(f"results/sequences/lego/{s[len('lego-'):]}.zarr: " in package_log for s in sessions
               if s.startswith("lego-") and s != "lego-objcal")
    ingest_log = (workdir / "logs/ingest/lego.log").read_text()
    assert all(f"raw/{s}: " in ingest_log for s in sessions if s.startswith("lego-"))
    assert not any(p.name.startswith(".") for p in raw.iterdir())  # no temporary leftovers
    assert (workdir / "results/calibration/objects/lego_overlay.png").is_file()
    assert len(list((workdir / "results/ground_truth/lego").glob("*.parquet"))) == 27
    import pandas as pd

    acc = pd.read_csv(workdir / "results/reports/accuracy.csv")
    # the tiny config's board session is short, so only sanity bounds here; the targets (1 ms,
    # 1 mm, ...) are met on the default config (results/reports/accuracy.md, issue notes)
    row = acc[(acc.quantity == "time offset error")].iloc[0]
    assert row.value < 10.0  # ms
    assert (acc[acc.quantity == "per-frame GT error, median"].value < 10).all()  # mm and deg
    assert "Ground-truth accuracy" in (workdir / "results/reports/accuracy.md").read_text()
    # packaging: every sequence is a valid store, listed in the index
    from sixdof.sequences import open_sequence

    index = pd.read_csv(workdir / "results/sequences/index.csv")
    assert len(index) == 27 and set(index.scenario) == {"stability", "occlusion", "interaction"}
    # the object's sheet (written by its packaging job, read by the tracking jobs) is its index
    assert (workdir / "results/sequences/lego/sequences.csv").read_text() == \
        (workdir / "results/sequences/index.csv").read_text()
    seq = open_sequence(workdir / "results/sequences/lego/occlusion_h_45.zarr")
    assert seq.attrs["params"]["occlusion_percent"] == 45 and len(seq) == index.frames.iloc[13]
    assert seq.depth_mm(0).shape == seq.rgb(0).shape[:2] and seq.extra("depth_corrected_mask", 0).dtype == bool
    markers = pd.read_csv(workdir / "results/reports/markers.csv").iloc[:-1]
    # the marker patches are restored, on static and moving scenes alike
    for scenario in ("stability", "occlusion", "interaction"):
        rows = markers[markers.sequence.str.contains(scenario)]
        assert rows.ours_object_rmse_mm.median() < 0.25 * rows.before_object_rmse_mm.median()
    # export to the release layout and BOP, then import the release back
    run_snakemake(["export", "--cores", "2", "--configfile", "config/tiny.yaml"], cwd=workdir)
    assert (workdir / "results/export/bop/000001/scene_gt.json").is_file()
    assert (workdir / "results/export/release/lego/geometry.ply").is_file()
    (workdir / "imp.yaml").write_text("exchange:\n  release_dir: results/export/release\n")
    run_snakemake(["import_release", "--cores", "2", "--configfile", "config/tiny.yaml", "imp.yaml"], cwd=workdir)
    back = open_sequence(workdir / "results/imported/lego/occlusion_h_45.zarr")
    assert np.array_equal(back.depth_mm(1), seq.depth_mm(1)) and np.allclose(back.poses[seq.valid], seq.poses[seq.valid])


@pytest.mark.workflow
def test_tiny_training_jobs(tiny_run):
    """synth -> train on the tiny config; then a new object reruns only what depends on it."""
    workdir = tiny_run
    from sixdof.synth import open_pairs
    from sixdof.training import load_model

    models = sorted(p.name for p in (workdir / "results/models").iterdir())
    assert models == ["garon2017_lego", "generic", "loo_lego", "multi", "specific_lego", "sweep_dt10_dr15_lego",
                      "sweep_dt30_dr15_lego"]
    net, meta = load_model(workdir / "results/models/multi")
    assert meta["objects"] == ["lego", "lmo_ape"] and meta["network"]["architecture"] == "garon2018"
    assert load_model(workdir / "results/models/garon2017_lego")[1]["sampler"] == "uniform2017"
    assert (workdir / "results/training/multi.png").stat().st_size > 1000
    assert open_pairs(workdir / "results/synth/lego-paper-dt30-dr20.zarr").attrs["n_pairs"] == 96
    assert not (workdir / "resources/checkpoints/multi").exists()    # removed once the model is saved
    assert (workdir / "benchmarks/train/multi.tsv").is_file() and (workdir / "benchmarks/synth/lego-paper-dt30-dr20.tsv").is_file()
    # each deep tracker runs the iterations its model's closed loop on held-out pairs chose
    import yaml

    from sixdof.predictions import read_predictions

    ev = {}
    for f in ("config.yaml", "config/tiny.yaml"):  # the run's evaluate section: config.yaml, then tiny
        ev.update(yaml.safe_load((workdir / f).read_text()).get("evaluate", {}))
    k_max = ev.get("max_iterations", 3)
    for tracker, model in (("specific", "specific_lego"), ("generic", "generic"), ("sweep_dt10_dr15", "sweep_dt10_dr15_lego")):
        loop = json.loads((workdir / f"results/closed_loop/{model}/lego.json").read_text())
        assert [c["k"] for c in loop["curve"]] == list(range(k_max + 1)) and loop["pairs"] > 0
        assert loop["iterations"] == 1 + int(np.argmin([c["score"] for c in loop["curve"][1:]]))
        _, meta = read_predictions(workdir / f"results/predictions/{tracker}/lego/occlusion_0.parquet")
        assert meta["iterations"] == loop["iterations"]
    # one more object for generic training: its pairs, and only the models that see it
    (workdir / "more.yaml").write_text("objects:\n  other: [lmo_ape, ycb_025_mug]\n")
    proc = run_snakemake(["train", "-n", "--quiet", "rules", "--configfile", "config/tiny.yaml", "more.yaml"], cwd=workdir)
    jobs = job_counts(proc.stdout)
    assert jobs["synthesize"] == 1 and jobs["train_model"] == 3     # multi, generic, loo_lego
    assert jobs["models_report"] == 1
    assert jobs.get("prepare_object") == 1 and not {"simulate_calibration_sessions", "simulate_object_sessions"} & set(jobs)
    # the whole DAG: the trackers using those models are rerun and rescored, nothing else
    jobs = job_counts(run_snakemake(["-n", "--quiet", "rules", "--configfile", "config/tiny.yaml", "more.yaml"],
                                    cwd=workdir).stdout)
    assert jobs == {"prepare_object": 1, "gather_models_info": 1, "synthesize": 1, "train_model": 3, "models_report": 1,
                    "closed_loop": 3, "track": 3, "tables": 1, "plots": 1, "all": 1, "total": 16}


@pytest.mark.workflow
def test_the_fine_tuning_study_scores_a_model_of_a_finished_run(tiny_run, tmp_path):
    """scripts/study_finetune.py on the tiny run: a trained model run on the run's sequences and
    scored next to the run's Static row."""
    import subprocess
    import sys

    import pandas as pd

    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, str(root / "scripts/study_finetune.py"), "--run", str(tiny_run), "--name", "s",
                           "--model", "results/models/specific_lego", "--eval", "lego", "--only", "stability_near", "--iterations", "1",
                           "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    t = pd.read_csv(tmp_path / "s/table3.csv").set_index("tracker")
    assert list(t.index) == ["s", "static"] and t.loc["static", "stability_mm_near"] == 0
    assert np.isfinite(t.loc["s", "stability_mm_near"]) and np.isnan(t.loc["s", "occlusion_mm_0"])   # stability only
    assert "| s |" in proc.stdout
    # behind the alpha-beta filter with gains 1 and no velocity: the same estimates, so the same scores
    proc = subprocess.run([sys.executable, str(root / "scripts/study_finetune.py"), "--run", str(tiny_run), "--name", "f",
                           "--model", "results/models/specific_lego", "--eval", "lego", "--only", "stability_near", "--iterations", "1",
                           "--filter", "1", "1", "0", "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    f = pd.read_csv(tmp_path / "f/table3.csv").set_index("tracker")
    assert np.isclose(f.loc["f", "stability_mm_near"], t.loc["s", "stability_mm_near"], rtol=1e-6)
    proc = subprocess.run([sys.executable, str(root / "scripts/study_finetune.py"), "--run", str(tiny_run), "--name", "s",
                           "--model", "results/models/specific_lego", "--eval", "dragon", "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "no packaged sequence" in proc.stderr and "dragon" in proc.stderr


@pytest.mark.workflow
def test_the_resolution_study_scores_held_out_pairs_and_captured_steps(tiny_run, tmp_path):
    """scripts/study_resolution.py on the tiny run: the held-out split is the model's own (its
    no-step residuals are the split's true turns, recomputed here from the labels with scipy),
    a store the model never trained on is scored whole, and the captured steps are counted."""
    import subprocess
    import sys

    from scipy.spatial.transform import Rotation

    from sixdof.closed_loop import validation_mask
    from sixdof.synth import open_pairs

    root = Path(__file__).resolve().parents[1]
    store = "results/synth/lego-paper-dt30-dr20.zarr"
    out = tmp_path / "res.json"
    proc = subprocess.run([sys.executable, str(root / "scripts/study_resolution.py"), "--run", str(tiny_run), "--store", store,
                           "--models", "specific_lego", "garon2017_lego", "--sequences", "occlusion_0", "--json", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads(out.read_text())
    g = open_pairs(tiny_run / store)
    n, spec = int(g.attrs["n_pairs"]), g.attrs["spec"]
    tr = json.loads((tiny_run / "results/models/specific_lego/model.json").read_text())["training"]
    val = validation_mask(n, tr["seed"], tr["stores"].index(store), tr["val_fraction"])
    turns = np.rad2deg(Rotation.from_rotvec(np.asarray(g["label"][:], np.float64)[val, 3:] * np.deg2rad(spec["dr_deg"])).magnitude())
    spec_res = res["held_out"]["specific_lego"]
    assert spec_res["split"] == "validation split" and spec_res["pairs"] == int(val.sum())
    for b, lo, hi in zip(spec_res["bins"], (0, 3, 6, 10, 20), (3, 6, 10, 20, np.inf)):
        inside = turns[(turns >= lo) & (turns < hi)]
        assert b["pairs"] == len(inside)
        if len(inside):
            assert np.isclose(b["no_step_deg"], np.median(inside), atol=1e-6) and b["residual_deg"] >= 0
    garon = res["held_out"]["garon2017_lego"]
    assert garon["split"] == "never trained on" and garon["pairs"] == n
    rows = res["captured"]["specific_lego"]
    assert [r["sequence"] for r in rows] == ["occlusion_0"] and rows[0]["frames"] > 0
    assert 0 <= rows[0]["rotation_helps"] <= 1 and -1 <= rows[0]["cos"] <= 1
    assert all(rows[0][k] >= 0 for k in ("bias_mm", "spread_mm", "bias_deg", "spread_deg"))
    proc = subprocess.run([sys.executable, str(root / "scripts/study_resolution.py"), "--run", str(tiny_run), "--store", store,
                           "--models", "specific_lego", "--lag", "0"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--lag must be at least 1" in proc.stderr


def test_the_resolution_study_tells_a_bias_from_a_jitter():
    """study_resolution's bias and spread of the step errors: known answers (a constant error is
    all bias; errors of opposite signs are all spread), translation and rotation apart."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "scripts/study_resolution.py"
    spec = importlib.util.spec_from_file_location("study_resolution", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    err = np.array([[3.0, 4.0, 0.0, 1.0, 0.0, 0.0], [3.0, 4.0, 0.0, -1.0, 0.0, 0.0]])
    out = mod.bias_and_spread(err)
    assert np.isclose(out["bias_mm"], 5.0) and np.isclose(out["spread_mm"], 0.0)
    assert np.isclose(out["bias_deg"], 0.0) and np.isclose(out["spread_deg"], 1.0)
    assert np.isnan(mod.bias_and_spread(np.zeros((0, 6)))["bias_mm"])


def test_real_raw_logs_replace_the_simulator(workdir, tmp_path):
    (workdir / "real.yaml").write_text(f"capture:\n  source: {tmp_path}\n")
    proc = run_snakemake(["simulate", "-n", "--configfile", "real.yaml"], cwd=workdir)
    assert "simulate_" not in proc.stdout


def _table3_cell(csv_path, tracker, column):
    import pandas as pd

    t = pd.read_csv(csv_path).set_index("tracker")
    return float(t.loc[tracker, column])


@pytest.mark.workflow
def test_tiny_full_reproduction_tables_and_report(tiny_run):
    """The whole DAG on the tiny config; the tables recomputed by hand from the per-frame files;
    the release CSV export scored back as an external tracker; the HTML report; bad inputs."""
    import pandas as pd
    import pyarrow.parquet as pq

    from sixdof.sequences import open_sequence

    workdir = tiny_run
    tables = workdir / "results/tables"
    for stem in ("table3", "table2", "speed"):
        for ext in ("csv", "md", "tex", "html"):
            assert (tables / f"{stem}.{ext}").stat().st_size > 100
    for png in ("error_vs_occlusion", "error_vs_speed", "jitter"):
        assert (workdir / f"results/plots/{png}.png").stat().st_size > 5000
    t3 = pd.read_csv(tables / "table3.csv").set_index("tracker")
    assert {"specific", "multi", "generic", "loo", "garon2017", "tan2015", "icp", "static", "ground_truth"} <= set(t3.index)
    gt_row = t3.loc["ground_truth", [c for c in t3.columns if c.startswith(("occlusion_", "interaction_"))]]
    assert np.nanmax(gt_row.to_numpy(float)) == 0 and t3.loc["ground_truth", "failures"] == 0
    assert np.nanmax(t3.loc["static", [c for c in t3.columns if c.startswith("stability_")]].to_numpy(float)) == 0

    def raw(tracker, seq):
        """Poses and reset flags read straight from a prediction file (no sixdof reader)."""
        df = pq.read_table(workdir / f"results/predictions/{tracker}/lego/{seq}.parquet").to_pandas()
        T = df[[f"T{i}{j}" for i in range(4) for j in range(4)]].to_numpy().reshape(-1, 4, 4)
        return T, df["reset"].to_numpy(bool)

    def store(seq):
        s = open_sequence(workdir / f"results/sequences/lego/{seq}.zarr")
        return s.poses, s.valid

    # occlusion 30 %: translation errors of h_30 and v_30 pooled, resets dropped, median
    errs = []
    for seq in ("occlusion_h_30", "occlusion_v_30"):
        T, reset = raw("static", seq)
        gt, valid = store(seq)
        keep = valid & ~reset
        errs += list(1000 * np.linalg.norm(T[keep, :3, 3] - gt[keep, :3, 3], axis=1))
    assert np.isclose(t3.loc["static", "occlusion_mm_30"], np.median(errs))
    # interaction, first translation bin (0, 12.5] mm/frame of ground-truth speed, free-hard left out
    errs = []
    for seq in ("interaction_translation", "interaction_rotation", "interaction_full"):
        T, reset = raw("specific", seq)
        gt, valid = store(seq)
        speed = np.full(len(gt), np.nan)
        speed[1:] = np.where(valid[1:] & valid[:-1], 1000 * np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1), np.nan)
        keep = valid & ~reset & (speed > 0) & (speed <= 12.5)
        errs += list(1000 * np.linalg.norm(T[keep, :3, 3] - gt[keep, :3, 3], axis=1))
    assert np.isclose(t3.loc["specific", "interaction_mm_(0,12.5]"], np.median(errs))
    # stability: median jitter over frames > 20 of the four near sequences, ICP
    jit = []
    for k in (1, 2, 3, 4):
        T, _ = raw("icp", f"stability_near_{k}")
        jit += list(1000 * np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)[20:])
    assert np.isclose(t3.loc["icp", "stability_mm_near"], np.median(jit))

    # the release CSV export of a tracker, scored back as an external tracker, gives its row
    run_snakemake(["results/export/predictions/static", "--cores", "2", "--configfile", "config/tiny.yaml"], cwd=workdir)
    assert (workdir / "results/export/predictions/static/lego_interaction_hard/prediction_pose.csv").is_file()
    (workdir / "ext.yaml").write_text("evaluate:\n  external: {static_csv: results/export/predictions/static}\n")
    proc = run_snakemake(["tables", "-n", "--quiet", "rules", "--configfile", "config/tiny.yaml", "ext.yaml"], cwd=workdir)
    assert job_counts(proc.stdout) == {"import_predictions": 1, "tables": 1, "total": 2}
    run_snakemake(["--cores", "2", "--configfile", "config/tiny.yaml", "ext.yaml"], cwd=workdir)
    t3 = pd.read_csv(tables / "table3.csv").set_index("tracker")
    cols = [c for c in t3.columns if c.startswith(("stability_", "occlusion_", "interaction_"))] + ["failures"]
    assert np.allclose(t3.loc["static_csv", cols].to_numpy(float), t3.loc["static", cols].to_numpy(float), equal_nan=True)

    # the report holds the tables and plots
    run_snakemake(["--report", "report.html", "--configfile", "config/tiny.yaml", "ext.yaml"], cwd=workdir)
    html = (workdir / "report.html").read_text(errors="replace")
    assert "table3.html" in html and "error_vs_occlusion.png" in html and "accuracy.md" in html

    # a full run leaves nothing to do
    proc = run_snakemake(["-n", "--configfile", "config/tiny.yaml", "ext.yaml"], cwd=workdir)
    assert "Nothing to be done" in proc.stdout + proc.stderr

    # bad inputs on the real DAG: each job fails naming the file, and leaves no output behind
    def fails(target, rule, configs=("config/tiny.yaml",), needle=""):
        proc = run_snakemake([target, "--cores", "1", "--forcerun", rule, "--configfile", *configs], cwd=workdir,
                             check=False)
        log = "".join(p.read_text(errors="replace") for p in (workdir / "logs").rglob("*.log"))
        assert proc.returncode != 0 and needle in proc.stdout + proc.stderr + log, needle
        assert not (workdir / target).exists()

    # a tracking job finds its stores in the object's sheet and checks each: a store gone is named
    store = workdir / "results/sequences/lego/occlusion_h_30.zarr"
    store.rename(store.with_suffix(".away"))
    fails("results/predictions/static/lego/occlusion_0.parquet", "track", needle="occlusion_h_30.zarr, does not exist")
    store.with_suffix(".away").rename(store)
    model = workdir / "results/models/specific_lego/model.safetensors"
    good = model.read_bytes()
    model.write_bytes(good[: len(good) // 2])
    fails("results/predictions/specific/lego/occlusion_0.parquet", "track", needle="model.safetensors")
    model.write_bytes(good)
    shard = next((workdir / "results/sequences/lego/occlusion_0.zarr/depth/c").rglob("*"))
    while shard.is_dir():
        shard = next(shard.iterdir())
    shard.unlink()
    fails("results/predictions/static/lego/occlusion_0.parquet", "track", needle="truncated")
    csv = workdir / "results/export/predictions/static/lego_occlusion_0/prediction_pose.csv"
    csv.write_text("\n".join(csv.read_text().splitlines()[:-3]) + "\n")
    fails("results/predictions/static_csv/lego/occlusion_0.parquet", "import_predictions",
          ("config/tiny.yaml", "ext.yaml"), needle="prediction_pose.csv")



def test_tiny_fine_tuning_from_a_pretrained_model(tiny_run):
    """train.init: pretrained on the real DAG, the tiny run's generic model standing in for the
    committed one: specific, multi, leave-one-out and the Table 2 sweep are fine-tuned from it,
    generic is not trained but used as it is by its tracker; the tiny run's 2017 model stands in
    for the 2017 baseline's pretrained start, which garon2017_lego is fine-tuned from."""
    import shutil

    from sixdof.training import load_model
    from sixdof.units import m_to_mm

    workdir = tiny_run
    shutil.copytree(workdir / "results/models/generic", workdir / "pre/generic")
    shutil.copytree(workdir / "results/models/garon2017_lego", workdir / "pre/garon2017")
    (workdir / "pre.yaml").write_text("train:\n  init: pretrained\n  pretrained: pre/generic\n  finetune_lr: 0.0002\n"
                                      "models:\n  garon2017:\n    pretrained: pre/garon2017\n")
    jobs = job_counts(run_snakemake(["train", "-n", "--quiet", "rules", "--configfile", "config/tiny.yaml", "pre.yaml"],
                                    cwd=workdir).stdout)
    # specific_lego, multi, loo_lego, the sweep's two (Dt 10 / 30 at Dr 15) and garon2017_lego: the
    # tiny run trained the sweep and the 2017 model from random weights, and fine-tuned each is another model
    assert jobs["train_model"] == 6 and jobs["models_report"] == 1
    assert jobs["synth_hands"] == 1                                    # the fine-tuning hands' sprite bank
    run_snakemake(["results/models/specific_lego", "results/models/garon2017_lego", "--cores", "1",
                   "--configfile", "config/tiny.yaml", "pre.yaml"], cwd=workdir)
    _, meta = load_model(workdir / "results/models/specific_lego")
    _, pre = load_model(workdir / "pre/generic")
    assert meta["training"]["init"]["model"] == "pre/generic" and meta["training"]["lr"] == 0.0002
    assert meta["training"]["hands"] == {"bank": "results/synth/hands.npz", "probability": 0.75, "palm_mm": [0, 120]}  # config.yaml
    assert "hands" not in pre["training"]
    assert meta["training"]["init"]["config_hash"] == pre["training"]["config_hash"] and meta["mean"] == pre["mean"]
    # the 2017 baseline: the same recipe from its own network's start
    _, g17 = load_model(workdir / "results/models/garon2017_lego")
    _, g17_pre = load_model(workdir / "pre/garon2017")
    assert g17["network"]["architecture"] == "garon2017" and g17["training"]["init"]["model"] == "pre/garon2017"
    assert g17["training"]["lr"] == 0.0002 and g17["training"]["hands"] == meta["training"]["hands"]
    assert g17["training"]["init"]["config_hash"] == g17_pre["training"]["config_hash"] and g17["mean"] == g17_pre["mean"]
    # the generic tracker reads the pretrained folder: its jobs wait for no training
    proc = run_snakemake(["results/predictions/generic/lego/occlusion_0.parquet", "-n", "--quiet", "rules",
                          "--forcerun", "track", "--configfile", "config/tiny.yaml", "pre.yaml"], cwd=workdir)
    assert "train_model" not in job_counts(proc.stdout)
    # a run whose own pairs differ from the pretrained model's (synth.dr_deg): the specific model
    # fine-tunes on the run's, the pretrained generic is still scored on the pairs it was trained on
    (workdir / "dr.yaml").write_text("synth:\n  dr_deg: 15\n")
    proc = run_snakemake(["results/closed_loop/generic/lego.json", "results/closed_loop/specific_lego/lego.json", "-n",
                          "--forcerun", "closed_loop", "--configfile", "config/tiny.yaml", "pre.yaml", "dr.yaml"],
                         cwd=workdir)
    inputs = {line.split("output: ")[1].strip(): prev.split("input: ")[1] for prev, line in
              zip(proc.stdout.splitlines(), proc.stdout.splitlines()[1:]) if "output: results/closed_loop/" in line}
    dt_mm = round(float(m_to_mm(pre["dt_m"])))
    assert pre["dr_deg"] != 15 and f"lego-{pre['sampler']}-dt{dt_mm}-dr{round(pre['dr_deg'])}.zarr" in inputs[
        "results/closed_loop/generic/lego.json"]
    assert f"lego-{pre['sampler']}-dt{dt_mm}-dr15.zarr" in inputs["results/closed_loop/specific_lego/lego.json"]
