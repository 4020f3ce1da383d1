#!/usr/bin/env python
"""Run Snakemake and measure where the CPU went: its wall time, the CPU time of Snakemake's own
process (scheduling, DAG updates, job start-up in the main process) and of everything it started
(the jobs), from /proc and getrusage.

    .venv/bin/python scripts/measure_run.py --out results/benchmarks/run.json -- --cores 2
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def self_cpu_s(pid: int) -> float | None:
    """utime + stime of one process (not its children), seconds; None once it has exited."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/benchmarks/run.json")
    ap.add_argument("args", nargs=argparse.REMAINDER, help="snakemake arguments, after --")
    a = ap.parse_args()
    args = a.args[1:] if a.args[:1] == ["--"] else a.args
    t0 = time.perf_counter()
    proc = subprocess.Popen([str(ROOT / ".venv/bin/snakemake"), *args])
    own = 0.0
    while proc.poll() is None:
        v = self_cpu_s(proc.pid)
        own = v if v is not None else own
        time.sleep(0.5)
    wall = time.perf_counter() - t0
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    total = ru.ru_utime + ru.ru_stime
    res = {"args": args, "returncode": proc.returncode, "wall_s": wall, "cpu_total_s": total,
           "snakemake_own_cpu_s": own, "snakemake_share": own / total if total else None}
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))
    sys.exit(proc.returncode)


if __name__ == "__main__":
    main()
