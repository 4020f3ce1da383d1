#!/usr/bin/env python
"""How long Snakemake takes to parse the workflow and build its DAG (``snakemake -n``), on the
default config and at the paper's scale, median of --repeat runs; with --baseline <commit>, the
same on a worktree of that commit in the same run (the naive way: the package imported whole
at parse time, the OpenGL probe on every invocation).

The SLURM executor plugin runs ``scontrol show config`` (10 s timeout) when Snakemake imports it,
on every invocation: where SLURM's client tools are installed but no controller answers (this
machine after scripts/test_slurm.sh) that alone costs about 9 s. By default the runs here see a
stub ``scontrol`` that fails at once, as on a machine without SLURM (``--real-scontrol`` keeps
the real one).

    .venv/bin/python scripts/benchmark_dag.py --baseline c09e6e0 --out results/benchmarks/dag.json
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(ROOT / ".venv/bin/snakemake")
CONFIGS = {"default": [], "paper": ["--configfile", "config/paper.yaml"]}


def time_dry_run(tree: Path, args: list, repeat: int, stub_dir=None) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    if stub_dir:
        env["PATH"] = f"{stub_dir}:{env['PATH']}"
    env.pop("PYOPENGL_PLATFORM", None)  # as a newcomer's shell: nothing chosen yet
    times = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as wd:  # a fresh working directory: no results, no metadata
            for name in ("Snakefile", "rules", "workflow_scripts", "config", "config.yaml", "envs", "docs", "profiles",
                         "schemas"):
                if (tree / name).exists():
                    os.symlink(tree / name, Path(wd) / name)
            os.symlink(ROOT / "data", Path(wd) / "data")
            t0 = time.perf_counter()
            subprocess.run([SNAKEMAKE, "-n", "--quiet", "all", *args], cwd=wd, env=env, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline", help="a commit to measure the same way, in a temporary worktree")
    ap.add_argument("--out", default="results/benchmarks/dag.json")
    ap.add_argument("--real-scontrol", action="store_true", help="keep SLURM's scontrol on PATH (module docstring)")
    a = ap.parse_args()
    stub = None
    if not a.real_scontrol:
        stub = tempfile.mkdtemp()
        (Path(stub) / "scontrol").write_text("#!/bin/sh\nexit 1\n")
        (Path(stub) / "scontrol").chmod(0o755)
    trees = {"this tree": ROOT}
    tmp = None
    if a.baseline:
        tmp = tempfile.mkdtemp()
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", tmp, a.baseline], check=True)
        trees[a.baseline] = Path(tmp)
    res = {}
    try:
        for label, tree in trees.items():
            res[label] = {c: time_dry_run(tree, args, a.repeat, stub) for c, args in CONFIGS.items()}
            print(f"{label:>12s}: snakemake -n  default {res[label]['default']:.2f} s, paper {res[label]['paper']:.2f} s",
                  flush=True)
    finally:
        if tmp:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", tmp], check=False)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"repeat": a.repeat, "stub_scontrol": stub is not None, "median_s": res},
                                      indent=2) + "\n")


if __name__ == "__main__":
    main()
