"""The paper's score tables from per-frame results (Garon et al. 2018, Tables 2 and 3).

:func:`frame_scores` turns one sequence's predictions into per-frame rows (the measure of its
scenario, in mm and degrees, geodesic angle); :func:`table3` aggregates rows of many sequences and
trackers as the paper does:

- stability: the median jitter per kind (near, far, occluded), frames with index <= 20 skipped;
- occlusion: the median error per occlusion percentage, h and v merged, reset frames dropped;
- interaction: the median error per ground-truth speed bin (translation bins over 0-50 mm/frame,
  rotation bins over 0-75 degrees/frame, 4 equal bins each), the free-hard sequences left out;
- failures: the number of failures on the free-hard sequences.

:func:`table2` is the Dt/Dr sweep, :func:`speed_table` the time per frame;
:func:`render_table` writes a table as CSV, Markdown, LaTeX and HTML.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .geometry import s_to_ms
from .metrics import binned_medians, ground_truth_speed, jitter, lost_frames, tracking_errors

SPEED_EDGES_MM = np.linspace(0.0, 50.0, 5)
SPEED_EDGES_DEG = np.linspace(0.0, 75.0, 5)
OCCLUSION_LEVELS = (0, 15, 30, 45, 60, 75)


def frame_scores(result: dict, gt_poses, gt_valid, scenario: str, params: dict) -> pd.DataFrame:
    """Per-frame rows of one sequence: ``frame, measure ('jitter' or 'error'), mm, deg`` plus the
    keys the tables group by (``kind`` for stability, ``occlusion_percent``, ``speed_mm``,
    ``speed_deg`` for interaction) and ``failures`` (the sequence's count, on every row)."""
    if scenario == "stability":
        i, mm, deg = jitter(result["pose"], lost=lost_frames(result["pose"], gt_valid))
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


def score_sequences(tracker: str, pred_paths, stores) -> pd.DataFrame:
    """:func:`frame_scores` rows of one tracker over sequences (prediction files and the stores
    holding their ground truth, in the same order), with ``tracker``, ``object``, ``sequence``
    and ``scenario`` columns. A prediction file must belong to its store: same object, sequence
    and frame count (``ValueError`` naming both otherwise)."""
    from .predictions import read_predictions
    from .scenarios import parse_sequence
    from .sequences import open_sequence

    parts = []
    for pred, store in zip(pred_paths, stores):
        res, meta = read_predictions(pred)
        seq = open_sequence(store)
        if len(res["pose"]) != len(seq) or meta.get("sequence", seq.name) != seq.name or \
                meta.get("object", seq.object) != seq.object:
            raise ValueError(f"{pred}: predictions of {meta.get('object')}/{meta.get('sequence')} "
                             f"({len(res['pose'])} frames) do not match {store} ({len(seq)} frames)")
        sp = parse_sequence(seq.name)
        df = frame_scores(res, seq.poses, seq.valid, sp["scenario"], sp["params"])
        tracked = ~res["reset"] & np.isfinite(res["pose"][:, 0, 0])
        df["time_ms"] = s_to_ms(res["time_s"][df["frame"].to_numpy()]) if tracked.any() else np.nan
        df.insert(0, "scenario", sp["scenario"])
        df.insert(0, "sequence", seq.name)
        df.insert(0, "object", seq.object)
        df.insert(0, "tracker", tracker)
        parts.append(df)
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def _bin_names(edges) -> list:
    """``(lo,hi]`` column names of speed bins."""
    return [f"({lo:g},{hi:g}]" for lo, hi in zip(edges[:-1], edges[1:])]


def table3(rows: pd.DataFrame, speed_edges_mm=SPEED_EDGES_MM, speed_edges_deg=SPEED_EDGES_DEG) -> pd.DataFrame:
    """One row per tracker, the paper's Table 3 columns. ``rows`` holds :func:`frame_scores`
    rows with ``tracker``, ``scenario`` and ``sequence`` columns added (:func:`score_sequences`).
    The interaction bins are ``speed_edges_*`` (Table 3: 0-50 mm and 0-75 degrees, 4 bins)."""
    # a run without some scenario has no column to group its rows by: those cells are NaN
    rows = rows.assign(**{c: np.nan for c in ("kind", "occlusion_percent", "speed_mm", "speed_deg", "motion")
                          if c not in rows})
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
        it = g[(g.scenario == "interaction") & (g.motion != "hard")]
        for unit, key, edges in (("mm", "speed_mm", speed_edges_mm), ("deg", "speed_deg", speed_edges_deg)):
            med, _ = binned_medians(it[unit], it[key], edges) if len(it) else (np.full(4, np.nan), None)
            for name, m in zip(_bin_names(edges), med):
                r[f"interaction_{unit}_{name}"] = m
        hard = g[(g.scenario == "interaction") & (g.motion == "hard")]
        # one count per sequence: every object's free-hard sequence has the same name
        keys = [c for c in ("object", "sequence") if c in hard]
        r["failures"] = int(hard.groupby(keys)["failures"].first().sum()) if len(hard) else 0
        out.append(r)
    return pd.DataFrame(out)


# Table 2's interaction bins (the paper's headers): 0-40 mm and 0-16 degrees per frame, 4 bins
TABLE2_SPEED_EDGES_MM = np.linspace(0.0, 40.0, 5)
TABLE2_SPEED_EDGES_DEG = np.linspace(0.0, 16.0, 5)


def table2(rows: pd.DataFrame, settings: dict) -> pd.DataFrame:
    """The paper's Table 2 (the Dt/Dr sweep): ``settings`` maps a tracker name to its
    ``(dt_mm, dr_deg)``. Part (a) varies Dt at the lowest Dr and reports translation errors (mm);
    part (b) varies Dr at the lowest Dt and reports rotation errors (degrees), for the three
    scenarios (columns as :func:`table3`, without the unit in their names)."""
    dts = sorted({dt for dt, _ in settings.values()})
    drs = sorted({dr for _, dr in settings.values()})
    full = table3(rows, TABLE2_SPEED_EDGES_MM, TABLE2_SPEED_EDGES_DEG).set_index("tracker")
    out = []
    for part, unit, axis, values, fixed in (("a", "mm", "Dt (mm)", dts, ("dr", drs[0])),
                                            ("b", "deg", "Dr (deg)", drs, ("dt", dts[0]))):
        for v in values:
            want = (v, fixed[1]) if part == "a" else (fixed[1], v)
            names = [t for t, st in settings.items() if tuple(st) == want and t in full.index]
            if not names:
                continue
            r = full.loc[names[0]]
            row = {"part": part, "varied": axis, "value": v, "unit": unit}
            for col in full.columns:
                if f"_{unit}_" in col:
                    row[col.replace(f"_{unit}_", "_")] = r[col]
            out.append(row)
    return pd.DataFrame(out)


def render_table2(df: pd.DataFrame, digits: int = 2) -> dict:
    """Table 2 in the paper's layout: per scenario, part (a) (rows Dt, translation errors, mm)
    beside part (b) (rows Dr, rotation errors, degrees); CSV holds the whole table."""
    parts = {"md": [], "tex": [], "html": []}
    for title, prefix in TABLE3_BLOCKS:
        for part, name in (("a", "(a) impact of Dt on the translation error (mm)"),
                           ("b", "(b) impact of Dr on the rotation error (degrees)")):
            rows = df[df.part == part] if len(df) else df
            other = _bin_names(TABLE2_SPEED_EDGES_DEG if part == "a" else TABLE2_SPEED_EDGES_MM)
            cols = [c for c in df.columns if c.startswith(prefix) and c[len(prefix):] not in other]
            block = rows[["value"] + cols].rename(columns={"value": "Dt (mm)" if part == "a" else "Dr (deg)",
                                                           **{c: c[len(prefix):] for c in cols}})
            r = render_table(block, f"{title.split(' (')[0]}: {name}", digits)
            for k in parts:
                parts[k].append(r[k])
    return {"csv": df.to_csv(index=False), "md": "\n".join(parts["md"]), "tex": "\n".join(parts["tex"]),
            "html": "\n".join(parts["html"])}


def speed_table(rows: pd.DataFrame, labels: dict | None = None) -> pd.DataFrame:
    """Time per tracked frame (median and 90th percentile, ms) and frames/s per tracker, from the
    per-frame ``time_ms`` (reset frames excluded; everything the tracker does per frame)."""
    out = []
    for tracker, g in rows.groupby("tracker", sort=False):
        t = g["time_ms"].to_numpy(np.float64)
        t = t[np.isfinite(t)]
        med = float(np.median(t)) if len(t) else np.nan
        out.append({"tracker": (labels or {}).get(tracker, tracker), "frames": len(t), "median_ms": med,
                    "p90_ms": float(np.percentile(t, 90)) if len(t) else np.nan,
                    "fps": 1000.0 / med if len(t) and med > 0 else np.nan})
    return pd.DataFrame(out)


def speed_distribution(rows: pd.DataFrame) -> pd.DataFrame:
    """The ground-truth speed of the scored interaction frames, per motion kind: frames, median,
    95th percentile and maximum in mm/frame and degrees/frame. Each (object, sequence, frame)
    counts once, whatever the number of trackers scored on it."""
    cols = ["motion", "frames", "mm_median", "mm_p95", "mm_max", "deg_median", "deg_p95", "deg_max"]
    if "speed_mm" not in rows or not (rows.scenario == "interaction").any():
        return pd.DataFrame(columns=cols)
    it = rows[rows.scenario == "interaction"]
    it = it.drop_duplicates([c for c in ("object", "sequence", "frame") if c in it])
    out = []
    for motion, g in it.groupby("motion", sort=False):
        r = {"motion": motion, "frames": len(g)}
        for unit in ("mm", "deg"):
            v = g[f"speed_{unit}"].to_numpy(np.float64)
            v = v[np.isfinite(v)]
            r.update({f"{unit}_median": float(np.median(v)) if len(v) else np.nan,
                      f"{unit}_p95": float(np.percentile(v, 95)) if len(v) else np.nan,
                      f"{unit}_max": float(v.max()) if len(v) else np.nan})
        out.append(r)
    return pd.DataFrame(out, columns=cols)


def speed_line(speeds: pd.DataFrame) -> str:
    """One sentence giving :func:`speed_distribution` under Table 3."""
    if not len(speeds):
        return ""
    parts = [f"{r.motion}: median {r.mm_median:.1f} / p95 {r.mm_p95:.1f} / max {r.mm_max:.1f} mm and "
             f"{r.deg_median:.1f} / {r.deg_p95:.1f} / {r.deg_max:.1f} deg per frame ({r.frames} frames)"
             for r in speeds.itertuples(index=False)]
    return "Ground-truth speed of the scored interaction frames, " + "; ".join(parts) + "."


def _empty_bin_notes(speeds: pd.DataFrame, edges_mm=SPEED_EDGES_MM, edges_deg=SPEED_EDGES_DEG) -> dict:
    """``{column: note}`` for the interaction speed bins that no scored ground-truth frame of the
    binned (not free-hard) sequences reaches: the cell says so instead of '-'."""
    binned = speeds[speeds.motion != "hard"] if len(speeds) else speeds
    notes = {}
    for unit, edges, what in (("mm", edges_mm, "translation"), ("deg", edges_deg, "rotation")):
        top = float(binned[f"{unit}_max"].max()) if len(binned) else np.nan
        if not np.isfinite(top):
            continue
        for name, lo in zip(_bin_names(edges), edges[:-1]):
            if lo >= top:
                notes[f"interaction_{unit}_{name}"] = f"none: fastest {what} {top:.1f} {unit}/frame"
    return notes


TABLE3_BLOCKS = (("Stability scenario (mm/frame, degree/frame)", "stability_"),
                 ("Occlusion scenario (mm, degrees)", "occlusion_"),
                 ("Interaction scenario (mm, degrees; speed per frame)", "interaction_"))


def render_table3(df: pd.DataFrame, labels: dict | None = None, digits: int = 2,
                  speeds: pd.DataFrame | None = None) -> dict:
    """Table 3 in the paper's layout: three blocks (stability, occlusion, interaction with the
    failure count), one row per tracker, as CSV (the whole table), Markdown, LaTeX and HTML.
    With ``speeds`` (:func:`speed_distribution`), a speed bin that no ground-truth frame
    reaches says so in its cells (Markdown, LaTeX, HTML; the CSV keeps it empty), and a line
    under the interaction block gives the speed distribution per motion kind."""
    shown = df.copy()
    shown.insert(0, "method", [(labels or {}).get(t, t) for t in shown["tracker"]])
    notes = _empty_bin_notes(speeds) if speeds is not None else {}
    parts = {"md": [], "tex": [], "html": []}
    for title, prefix in TABLE3_BLOCKS:
        cols = [c for c in shown.columns if c.startswith(prefix)] + (["failures"] if prefix == "interaction_" else [])
        block = shown[["method"] + cols].astype(object)
        for c, note in notes.items():
            if c in block:
                block[c] = [note if not isinstance(v, str) and np.isnan(v) else v for v in block[c]]
        block = block.rename(columns={c: c[len(prefix):] for c in cols if c.startswith(prefix)})
        r = render_table(block, title, digits)
        if prefix == "interaction_" and speeds is not None and len(speeds):
            line = speed_line(speeds)
            r = {"md": r["md"] + "\n" + line + "\n", "tex": r["tex"] + "% " + line + "\n",
                 "html": r["html"] + f"<p>{line}</p>\n", "csv": r["csv"]}
        for k in parts:
            parts[k].append(r[k])
    return {"csv": shown.to_csv(index=False), "md": "\n".join(parts["md"]), "tex": "\n".join(parts["tex"]),
            "html": "\n".join(parts["html"])}


def render_table(df: pd.DataFrame, title: str, digits: int = 2) -> dict:
    """``{"csv": ..., "md": ..., "tex": ...}`` texts of a table (NaN shown as '-', +inf, a median
    over frames more than half of which the tracker reported lost, as 'lost')."""
    def fmt(x):
        if isinstance(x, (float, np.floating)):
            return f"{x:.{digits}f}" if np.isfinite(x) else ("lost" if x == np.inf else "-")
        return str(x)

    cols = list(df.columns)
    md = [f"**{title}**", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    esc = [c.replace("_", r"\_") for c in cols]
    tex = [r"\begin{tabular}{l" + "r" * (len(cols) - 1) + "}", r"\toprule", " & ".join(esc) + r" \\", r"\midrule"]
    tex += [" & ".join(fmt(v).replace("_", r"\_") for v in row) + r" \\" for row in df.itertuples(index=False)]
    tex += [r"\bottomrule", r"\end{tabular}"]
    html = f"<h3>{title}</h3>\n" + df.map(fmt).to_html(index=False)
    return {"csv": df.to_csv(index=False), "md": "\n".join(md) + "\n", "tex": "\n".join(tex) + "\n",
            "html": html + "\n"}


def write_table(texts: dict, stem) -> list:
    """Write ``texts`` (:func:`render_table`) to ``<stem>.<ext>`` atomically; returns the paths."""
    from pathlib import Path

    from . import atomic

    paths = []
    for ext, text in texts.items():
        p = Path(f"{stem}.{ext}")
        atomic.write_text(p, text)
        paths.append(p)
    return paths


# ------------------------------------------------------------------------ workflow jobs
def write_scores(tracker: str, pred_paths, stores, out_path) -> pd.DataFrame:
    """:func:`score_sequences` of one tracker, written atomically as parquet."""
    from . import atomic

    rows = score_sequences(tracker, pred_paths, stores)
    with atomic.atomic_path(out_path) as tmp:
        rows.to_parquet(tmp, index=False)
    return rows


def read_scores(paths) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True)


def check_sanity(t3: pd.DataFrame) -> None:
    """The ground-truth tracker must have zero error and no failure in the occlusion and
    interaction scenarios, and the static tracker zero jitter; ``ValueError`` otherwise (a
    broken protocol or scoring, not a bad tracker). The ground-truth tracker's jitter is that of
    the ground truth itself, the floor of the stability measure, and is reported as it is."""
    for name, prefixes in (("ground_truth", ("occlusion_", "interaction_", "failures")), ("static", ("stability_",))):
        row = t3[t3.tracker == name]
        if not len(row):
            continue
        cols = [c for c in t3.columns if c.startswith(prefixes)]
        vals = row[cols].to_numpy(np.float64)
        if np.nanmax(np.abs(vals), initial=0.0) > 1e-6:
            raise ValueError(f"sanity tracker {name!r} does not score zero on {cols}: {row[cols].to_dict('records')}")


def write_tables(table3_scores, table2_scores, labels: dict, settings: dict, out_dir) -> list:
    """Tables 3, 2 and the speed table from per-tracker score files, into ``out_dir`` as
    ``table3``, ``table2``, ``speed`` ``.csv/.md/.tex/.html``."""
    from pathlib import Path

    out_dir = Path(out_dir)
    rows3 = read_scores(table3_scores)
    t3 = table3(rows3)
    check_sanity(t3)
    speeds = speed_distribution(rows3)
    paths = write_table(render_table3(t3, labels, speeds=speeds), out_dir / "table3")
    paths += write_table(render_table(speeds, "Ground-truth speed of the scored interaction frames (per frame)"),
                         out_dir / "speeds")
    rows2 = read_scores(table2_scores) if table2_scores else None
    t2 = table2(rows2, settings) if rows2 is not None else pd.DataFrame(columns=["part", "varied", "value", "unit"])
    paths += write_table(render_table2(t2), out_dir / "table2")
    from . import atomic
    from .findings import findings, render_findings

    atomic.write_text(out_dir / "findings.md", render_findings(findings(t3, t2)))
    paths.append(out_dir / "findings.md")
    rows_all = pd.concat([rows3, rows2] if rows2 is not None else [rows3], ignore_index=True)
    paths += write_table(render_table(speed_table(rows_all, labels), "Time per frame on this machine"), out_dir / "speed")
    return paths
