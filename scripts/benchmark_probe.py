#!/usr/bin/env python
"""The OpenGL probe every render job runs once (``sixdof.render.select_platform``), against the
naive probe that imports pyrender and opens its offscreen renderer, in the same run, the two
interleaved in each repeat. Both run in a fresh interpreter, as in a job, without
``$PYOPENGL_PLATFORM`` (which would skip the probe).

    .venv/bin/python scripts/benchmark_probe.py --repeats 5
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from sixdof.render import _PROBES  # noqa: E402

NAIVE = ("import os, sys; os.environ['PYOPENGL_PLATFORM'] = sys.argv[1]\n"
         "import pyrender; r = pyrender.OffscreenRenderer(8, 8); r.delete()\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--platform", default="egl", choices=sorted(_PROBES))
    args = ap.parse_args()
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    runs = {"probe": [sys.executable, "-c", _PROBES[args.platform]], "naive": [sys.executable, "-c", NAIVE, args.platform]}
    times: dict = {k: [] for k in runs}
    ok: dict = {}
    for _ in range(args.repeats):
        for name, cmd in runs.items():
            t = time.perf_counter()
            ok[name] = subprocess.run(cmd, capture_output=True, env=env, timeout=120).returncode == 0
            times[name].append(time.perf_counter() - t)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(json.dumps({"platform": args.platform, "context_made": ok, "median_s": med,
                      "speedup": med["naive"] / med["probe"], "all_s": times}, indent=1))


if __name__ == "__main__":
    main()
