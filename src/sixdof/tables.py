"""The paper's score tables from per-frame results (Garon et al. 2018, Tables 2 and 3).

:func:`frame_scores` turns one sequence's predictions into per-frame rows (the measure of its
scenario, in mm and degrees, geodesic angle); :func:`table3` aggregates rows of many sequences and
trackers as the paper does:

- stability: the median jitter per kind (near, far, occluded), frames with index <= 20 skipped;
- occlusion: the median error per occlusion percentage, h and v merged, reset frames dropped;
- interaction: the median error per ground-truth speed bin (translation bins over 0-50 mm/frame,
  rotation bins over 0-75 degrees/frame, 4 equal bins each), the free-hard sequences left out;
- failures: the number of failures on the free-hard sequences.

:func:`render_table` writes a table as CSV, Markdown and LaTeX.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .metrics import binned_medians, ground_truth_speed, jitter, tracking_errors

SPEED_EDGES_MM = np.linspace(0.0, 50.0, 5)
SPEED_EDGES_DEG = np.linspace(0.0, 75.0, 5)
OCCLUSION_LEVELS = (0, 15, 30, 45, 60, 75)


def frame_scores(result: dict, gt_poses, gt_valid, scenario: str, params: dict) -> pd.DataFrame:
    """Per-frame rows of one sequence: ``frame, measure ('jitter' or 'error'), mm, deg`` plus the
    keys the tables group by (``kind`` for stability, ``occlusion_percent``, ``speed_mm``,
    ``speed_deg`` for interaction) and ``failures`` (the sequence's count, on every row)."""
    if scenario == "stability":
        i, mm, deg = jitter(result["pose"])
        df = pd.DataFrame({"frame": i, "measure": "jitter", "mm": mm, "deg": deg, "kind": params["kind"]})
    else:
        i, mm, deg = tracking_errors(result["pose"], gt_poses, gt_valid, result["reset"])
        df = pd.DataFrame({"frame": i, "measure": "error", "mm": mm, "deg": deg})
        if scenario == "occlusion":
            df["occlusion_percent"] = int(params["occlusion_percent"])
        else:
            s_mm, s_deg = ground_truth_speed(gt_poses, gt_valid)
            df["speed_mm"], df["speed_deg"] = s_mm[i], s_deg[i]
            df["motion"] = params["motion"]
    df["failures"] = int(np.asarray(result["failure"]).sum())
    return df


def table3(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per tracker, the paper's Table 3 columns. ``rows`` holds :func:`frame_scores`
    rows with ``tracker``, ``scenario`` and ``sequence`` columns added."""
    out = []
    for tracker, g in rows.groupby("tracker", sort=False):
        r = {"tracker": tracker}
        st = g[g.scenario == "stability"]
        for unit in ("mm", "deg"):
            for kind in ("near", "far", "occluded"):
                v = st.loc[st.kind == kind, unit]
                r[f"stability_{unit}_{kind}"] = float(np.median(v)) if len(v) else np.nan
        oc = g[g.scenario == "occlusion"]
        for unit in ("mm", "deg"):
            for p in OCCLUSION_LEVELS:
                v = oc.loc[oc.occlusion_percent == p, unit]
                r[f"occlusion_{unit}_{p}"] = float(np.median(v)) if len(v) else np.nan
        it = g[(g.scenario == "interaction") & (g.get("motion") != "hard")]
        for unit, key, edges in (("mm", "speed_mm", SPEED_EDGES_MM), ("deg", "speed_deg", SPEED_EDGES_DEG)):
            med, _ = binned_medians(it[unit], it[key], edges) if len(it) else (np.full(4, np.nan), None)
            for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
                r[f"interaction_{unit}_({lo:g},{hi:g}]"] = med[k]
        hard = g[(g.scenario == "interaction") & (g.get("motion") == "hard")]
        r["failures"] = int(hard.groupby("sequence")["failures"].first().sum()) if len(hard) else 0
        out.append(r)
    return pd.DataFrame(out)


def render_table(df: pd.DataFrame, title: str, digits: int = 2) -> dict:
    """``{"csv": ..., "md": ..., "tex": ...}`` texts of a table (NaN shown as '-')."""
    def fmt(x):
        if isinstance(x, (float, np.floating)):
            return "-" if not np.isfinite(x) else f"{x:.{digits}f}"
        return str(x)

    cols = list(df.columns)
    md = [f"**{title}**", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    esc = [c.replace("_", r"\_") for c in cols]
    tex = [r"\begin{tabular}{l" + "r" * (len(cols) - 1) + "}", r"\toprule", " & ".join(esc) + r" \\", r"\midrule"]
    tex += [" & ".join(fmt(v).replace("_", r"\_") for v in row) + r" \\" for row in df.itertuples(index=False)]
    tex += [r"\bottomrule", r"\end{tabular}"]
    return {"csv": df.to_csv(index=False), "md": "\n".join(md) + "\n", "tex": "\n".join(tex) + "\n"}
