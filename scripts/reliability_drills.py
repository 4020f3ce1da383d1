#!/usr/bin/env python
"""Reliability drills on the real DAG (config/tiny.yaml unless --config), each in its own copy of
the workflow under --work:

1. ``reference``: one uninterrupted run.
2. ``same_seed``: a second uninterrupted run from scratch; its tables and per-frame predictions
   are compared with the reference (bit for bit, and the largest pose difference if not).
3. ``killed``: a run killed with SIGKILL (Snakemake and every job process, the whole process
   group) at --kills points spread over the DAG (after a random share of the jobs has finished,
   drawn from --seed), each time resumed with ``--unlock`` then ``--rerun-incomplete``; its
   final tables must equal the reference's.
4. ``stage_kills``: a fresh run killed with SIGKILL while a job of each of --kill-in (default
   ``train_model`` and ``track``) has run for 3 s, then resumed the same way;
   its final tables must equal the reference's.
5. ``disk_full``: the DAG run up to one object's ground truth, then its ``package_object`` job
   (all its sequences) run with ``results/sequences`` on a tmpfs of --disk-kb KiB that a store
   cannot fit in (needs root to mount): the job must fail with the error in its log and leave no
   store, no temporary folder and none of the job's other outputs (the object's marker files);
   with the tmpfs unmounted the same job then writes a store identical to the reference's.

    .venv/bin/python scripts/reliability_drills.py --kills 5 --out results/drills.json

Exit status 0 when every drill passes. Timings and the job each kill interrupted are in --out.
"""
from __future__ import annotations

import argparse
import filecmp
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(ROOT / ".venv/bin/snakemake")
COPY = ("Snakefile", "rules", "workflow_scripts", "config", "config.yaml", "envs", "docs", "profiles")
TABLES = ("table3.csv", "table3.md", "table2.csv", "table2.md")
DRILLS = ("same_seed", "killed", "stage_kills", "disk_full")


def workflow_copy(dst: Path) -> Path:
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    for name in COPY:
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy2)(src, dst / name)
    os.symlink(ROOT / "data", dst / "data")
    return dst


def run(cwd: Path, configs, extra=(), log="run.log") -> float:
    t0 = time.time()
    with open(cwd / log, "a") as fh:
        subprocess.run([SNAKEMAKE, "--cores", "2", *extra, "--configfile", *configs], cwd=cwd, stdout=fh,
                       stderr=subprocess.STDOUT, check=True)
    return time.time() - t0


def total_jobs(cwd: Path, configs) -> int:
    out = subprocess.run([SNAKEMAKE, "-n", "--quiet", "rules", "--configfile", *configs], cwd=cwd,
                         capture_output=True, text=True, check=True).stdout
    return int(re.search(r"^total\s+(\d+)$", out, re.M).group(1))


def finished_jobs(log: Path) -> int:
    return len(re.findall(r"^Finished jobid: \d+", log.read_text(errors="replace"), re.M)) if log.exists() else 0


def running_rules(log: Path) -> list:
    """Rules of the jobs this attempt started and had not finished when its log was read."""
    text = log.read_text(errors="replace") if log.exists() else ""
    started = {jid: rule for rule, jid in re.findall(r"^(?:local)?rule (\w+):\n(?:\s+.*\n)*?\s+jobid: (\d+)", text, re.M)}
    done = set(re.findall(r"^Finished jobid: (\d+)", text, re.M))
    return sorted({r for j, r in started.items() if j not in done})


def killed_run(cwd: Path, configs, kills: int, rng) -> list:
    """Run, SIGKILL the whole process group once a drawn number of jobs (over all attempts) has
    finished, unlock, resume with --rerun-incomplete; repeat; then finish the run."""
    total = total_jobs(cwd, configs)
    marks = sorted(rng.choice(np.arange(int(0.05 * total), int(0.95 * total)), kills, replace=False))
    events, done = [], 0
    for k, mark in enumerate(marks):
        log = cwd / f"killed_{k}.log"
        with open(log, "w") as fh:
            proc = subprocess.Popen([SNAKEMAKE, "--cores", "2", "--rerun-incomplete", "--configfile", *configs],
                                    cwd=cwd, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
            while proc.poll() is None and done + finished_jobs(log) < mark:
                time.sleep(0.2)
            if proc.poll() is not None:
                events.append({"after_jobs": int(mark), "killed": False, "note": "the run ended before this point"})
                break
            interrupted = running_rules(log)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        done += finished_jobs(log)
        events.append({"after_jobs": int(done), "of": total, "killed": True, "running": interrupted})
        print(f"kill {k + 1}: after {done} of {total} jobs, running {interrupted}", flush=True)
        subprocess.run([SNAKEMAKE, "--unlock", "--configfile", *configs], cwd=cwd, capture_output=True, check=True)
    run(cwd, configs, ["--rerun-incomplete"], log="killed_final.log")
    return events


def stage_kills(cwd: Path, configs, rules, delay_s: float = 3.0) -> list:
    """Kill the whole run while a job of each rule in ``rules`` runs (``delay_s`` after it
    started), unlock, go on; then finish the run."""
    events = []
    for k, rule in enumerate(rules):
        log = cwd / f"stage_{k}.log"
        with open(log, "w") as fh:
            proc = subprocess.Popen([SNAKEMAKE, "--cores", "2", "--rerun-incomplete", "--configfile", *configs],
                                    cwd=cwd, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
            seen = None
            while proc.poll() is None:
                if rule in running_rules(log):
                    seen = seen or time.time()
                    if time.time() - seen >= delay_s:
                        break
                time.sleep(0.1)
            if proc.poll() is not None:
                events.append({"rule": rule, "killed": False, "note": "no job of this rule ran before the run ended"})
                continue
            interrupted = running_rules(log)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        events.append({"rule": rule, "killed": rule in interrupted, "running": interrupted,
                       "after_jobs": finished_jobs(log)})
        print(f"stage kill {k + 1}: in {rule}, running {interrupted}", flush=True)
        subprocess.run([SNAKEMAKE, "--unlock", "--configfile", *configs], cwd=cwd, capture_output=True, check=True)
    run(cwd, configs, ["--rerun-incomplete"], log="stage_final.log")
    return events


def _store_digest(store: Path) -> str:
    import hashlib

    sys.path.insert(0, str(ROOT / "src"))
    from sixdof.sequences import open_sequence

    s = open_sequence(store)
    h = hashlib.sha256()
    for a in (s.rgb(slice(None)), s.depth_mm(slice(None)), s.poses, s.valid, s.timestamps):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def disk_full(cwd: Path, configs, ref: Path, size_kb: int) -> dict:
    """Package one object's sequences with ``results/sequences`` on a tiny tmpfs (see the module docstring)."""
    stores = sorted(p.relative_to(ref) for p in (ref / "results/sequences").glob("*/*.zarr"))
    if not stores:
        return {"ran": False, "note": "the reference run packaged no sequence"}
    store = stores[0]
    obj, seq = store.parent.name, store.stem
    run(cwd, configs, [f"results/ground_truth/{obj}/{seq}.parquet"], log="diskfull_prep.log")
    mnt = cwd / "results/sequences"
    mnt.mkdir(parents=True, exist_ok=True)
    m = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_kb}k", "tmpfs", str(mnt)], capture_output=True, text=True)
    if m.returncode != 0:
        return {"ran": False, "note": f"mount failed: {m.stderr.strip()}"}
    try:
        target = f"results/sequences/{obj}/{seq}.zarr"
        log = cwd / "diskfull.log"
        with open(log, "w") as fh:
            proc = subprocess.run([SNAKEMAKE, target, "--cores", "1", "--configfile", *configs], cwd=cwd,
                                  stdout=fh, stderr=subprocess.STDOUT)
        job_log = cwd / f"logs/package/{obj}.log"
        text = job_log.read_text(errors="replace") if job_log.exists() else log.read_text(errors="replace")
        left = sorted(str(p.relative_to(mnt)) for p in mnt.rglob("*"))
        others = sorted(str(p) for p in (cwd / f"results/markers/{obj}").glob("*"))
        error = next((ln.strip() for ln in reversed(text.splitlines()) if "No space left" in ln), "")
        res = {"ran": True, "sequence": f"{obj}/{seq}", "tmpfs_kb": size_kb, "job_failed": proc.returncode != 0,
               "error": error,
               "no_space_in_log": "No space left on device" in text or "ENOSPC" in text,
               "left_on_tmpfs": [x for x in left if x != obj], "other_outputs_left": others}
    finally:
        subprocess.run(["umount", str(mnt)], check=True)
    run(cwd, configs, [target], log="diskfull_resume.log")
    res["resumed_identical_to_reference"] = _store_digest(cwd / target) == _store_digest(ref / target)
    res["passed"] = bool(res["job_failed"] and res["no_space_in_log"] and not res["left_on_tmpfs"]
                         and not res["other_outputs_left"] and res["resumed_identical_to_reference"])
    return res


def compare_predictions(a: Path, b: Path) -> dict:
    import pyarrow.parquet as pq

    worst, files, identical = 0.0, 0, 0
    for fa in sorted((a / "results/predictions").rglob("*.parquet")):
        fb = b / fa.relative_to(a)
        ta, tb = pq.read_table(fa).to_pandas(), pq.read_table(fb).to_pandas()
        cols = [c for c in ta.columns if c.startswith("T")]
        d = np.nanmax(np.abs(ta[cols].to_numpy() - tb[cols].to_numpy()), initial=0.0)
        worst, files = max(worst, float(d)), files + 1
        identical += int(d == 0 and np.array_equal(np.isnan(ta[cols].to_numpy()), np.isnan(tb[cols].to_numpy())))
    return {"files": files, "bit_identical_poses": identical, "max_abs_pose_difference": worst}


def same_tables(a: Path, b: Path) -> dict:
    return {t: filecmp.cmp(a / "results/tables" / t, b / "results/tables" / t, shallow=False) for t in TABLES}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", nargs="+", default=["config/tiny.yaml"])
    ap.add_argument("--kills", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--work", default="/tmp/sixdof-drills")
    ap.add_argument("--out", default="results/drills.json")
    ap.add_argument("--kill-in", nargs="+", default=["train_model", "track"])
    ap.add_argument("--drills", nargs="+", default=list(DRILLS), choices=DRILLS,
                    help="the drills to run after the reference run (default: all)")
    ap.add_argument("--reuse-reference", action="store_true",
                    help="keep a finished reference run found under --work instead of running it again")
    ap.add_argument("--disk-kb", type=int, default=512)
    a = ap.parse_args()
    work = Path(a.work)
    report = {"config": a.config, "drills": a.drills}
    ref = work / "reference"
    if not (a.reuse_reference and all((ref / "results/tables" / t).is_file() for t in TABLES)):
        workflow_copy(ref)
        report["reference_s"] = run(ref, a.config)
    ok = True
    if "same_seed" in a.drills:
        again = workflow_copy(work / "same_seed")
        report["same_seed_s"] = run(again, a.config)
        report["same_seed_tables_identical"] = same_tables(ref, again)
        report["same_seed_predictions"] = compare_predictions(ref, again)
        ok &= all(report["same_seed_tables_identical"].values())
    if "killed" in a.drills:
        killed = workflow_copy(work / "killed")
        t0 = time.time()
        report["kills"] = killed_run(killed, a.config, a.kills, np.random.default_rng(a.seed))
        report["killed_total_s"] = time.time() - t0
        report["killed_tables_identical"] = same_tables(ref, killed)
        report["killed_predictions"] = compare_predictions(ref, killed)
        left = subprocess.run([SNAKEMAKE, "-n", "--configfile", *a.config], cwd=killed, capture_output=True, text=True)
        report["killed_nothing_left"] = "Nothing to be done" in left.stdout + left.stderr
        ok &= (all(report["killed_tables_identical"].values()) and report["killed_nothing_left"]
               and sum(e["killed"] for e in report["kills"]) >= min(a.kills, 5))
    if "stage_kills" in a.drills:
        staged = workflow_copy(work / "stage_kills")
        t0 = time.time()
        report["stage_kills"] = stage_kills(staged, a.config, a.kill_in)
        report["stage_kills_total_s"] = time.time() - t0
        report["stage_kills_tables_identical"] = same_tables(ref, staged)
        report["stage_kills_predictions"] = compare_predictions(ref, staged)
        ok &= all(e["killed"] for e in report["stage_kills"]) and all(report["stage_kills_tables_identical"].values())
    if "disk_full" in a.drills:
        report["disk_full"] = disk_full(workflow_copy(work / "disk_full"), a.config, ref, a.disk_kb)
        ok &= report["disk_full"].get("passed", False)
    report["passed"] = bool(ok)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
