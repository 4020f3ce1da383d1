"""Accuracy of the recovered ground truth against the simulator's hidden truth (the only reader of
``resources/truth``; skipped for real recordings). Errors: translation L2 in mm and geodesic
rotation angle in degrees (:mod:`sixdof.metrics`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import atomic
from .formats import read_json
from .geometry import inverse, m_to_mm, mm_to_m, s_to_ms
from .ground_truth import read_poses
from .metrics import pose_errors
from .scenarios import parse_sequence

TARGETS = {"time_offset_ms": 1.0, "kinect_mm": 1.0, "kinect_deg": 0.1, "object_mm": 1.5, "object_deg": 0.3,
           "static_gt_mm": 1.5, "static_gt_deg": 0.3, "moving_gt_mm": 1.0, "moving_gt_deg": 0.3}


def hidden_scope(sequence: str) -> tuple:
    """The report's scope of a sequence's hidden share: ``(order, sort key, label)``; stability per
    configuration, occlusion per nominal percentage, interaction per motion."""
    sp = parse_sequence(sequence)
    p = sp["params"]
    if sp["scenario"] == "stability":
        return (0, p["kind"], f"stability {p['kind']}")
    if sp["scenario"] == "occlusion":
        return (1, p["occlusion_percent"], f"occlusion {p['occlusion_percent']} % nominal")
    return (2, p["motion"], f"interaction {p['motion']}")


def accuracy_report(truth_root, sync_json, kinect_json, pivot_json, depth_json, objcal_jsons: dict,
                    gt_tables: dict, out_csv, out_md) -> pd.DataFrame:
    """``objcal_jsons``: object -> calibration JSON; ``gt_tables``: (object, sequence) -> table."""
    truth_root = Path(truth_root)
    rig = read_json(truth_root / "calib_checkerboard" / "truth.json")
    rows = []

    def add(quantity, scope, value, unit, target=None):
        rows.append({"quantity": quantity, "scope": scope, "value": float(value), "unit": unit,
                     "target": target, "met": None if target is None else bool(value <= target)})

    add("time offset error", "rig", float(s_to_ms(abs(read_json(sync_json)["delta_s"] - rig["delta_s"]))), "ms", TARGETS["time_offset_ms"])
    T_true = inverse(np.array(rig["T_knt_to_kntm"]))
    t_mm, r_deg = pose_errors(np.array(read_json(kinect_json)["T_kntm_to_knt"]), T_true)
    add("Kinect calibration error", "rig", t_mm, "mm", TARGETS["kinect_mm"])
    add("Kinect calibration error", "rig", r_deg, "deg", TARGETS["kinect_deg"])
    add("Kinect reprojection RMSE", "rig", read_json(kinect_json)["reprojection_rmse_px"], "px")
    piv = read_json(pivot_json)
    add("pivot radius error (mean)", "rig", piv["mean_radius_error_mm"], "mm")
    corners_true = np.array(rig["corners_brd_m"])
    for c in piv["corners"]:
        add("pivot corner position error", f"corner {c['corner_index']}",
            m_to_mm(np.linalg.norm(np.array(c["corner_brd_m"]) - corners_true[c["corner_index"]])), "mm")
    dc = read_json(depth_json)
    for z in (0.8, 1.5):  # residual bias after correction at typical distances
        measured = rig["depth_scale"] * z + rig["depth_offset_m"]
        add("depth error after correction", f"at {z} m", m_to_mm(abs(dc["scale"] * measured + dc["offset_m"] - z)), "mm")
        add("depth error without correction", f"at {z} m", m_to_mm(abs(measured - z)), "mm")
    for obj, p in objcal_jsons.items():
        tr = read_json(truth_root / f"{obj}-objcal" / "truth.json")
        t_mm, r_deg = pose_errors(np.array(read_json(p)["T_obj_to_objm"]), np.array(tr["T_obj_to_objm"]))
        add("object calibration error", obj, t_mm, "mm", TARGETS["object_mm"])
        add("object calibration error", obj, r_deg, "deg", TARGETS["object_deg"])
    per_scenario, hidden = {}, {}
    for obj, seq in gt_tables:  # the share of the object's pixels something in front hides, as simulated
        share = read_json(truth_root / f"{obj}-{seq}" / "truth.json").get("hidden_share_median")
        if share is not None:
            hidden.setdefault(hidden_scope(seq), []).append(share)
    for scope in sorted(hidden):
        add("object pixels hidden, median over sequences", scope[2], 100.0 * np.median(hidden[scope]), "%")
    for (obj, seq), p in gt_tables.items():
        _, _, est, valid = read_poses(p)
        true = np.load(truth_root / f"{obj}-{seq}" / "frames.npz")["T_obj_to_knt"]
        t_mm, r_deg = pose_errors(est[valid], true[valid])
        sp = parse_sequence(seq)
        per_scenario.setdefault(sp["scenario"], []).append((t_mm, r_deg, valid.size, valid.sum()))
        if sp["scenario"] == "interaction":  # the fastest motions, one by one
            per_scenario.setdefault(f"interaction {sp['params']['motion']}", []).append(
                (t_mm, r_deg, valid.size, valid.sum()))
    for sc, parts in per_scenario.items():
        t_all = np.concatenate([a for a, _, _, _ in parts])
        r_all = np.concatenate([b for _, b, _, _ in parts])
        kind = "static" if sc == "stability" else "moving"
        add("per-frame GT error, median", sc, np.median(t_all), "mm", TARGETS[f"{kind}_gt_mm"])
        add("per-frame GT error, median", sc, np.median(r_all), "deg", TARGETS[f"{kind}_gt_deg"])
        add("per-frame GT error, p95", sc, np.percentile(t_all, 95), "mm")
        add("per-frame GT error, p95", sc, np.percentile(r_all, 95), "deg")
        add("frames flagged invalid", sc, 100.0 * (1 - sum(v for *_, v in parts) / sum(n for *_, n, _ in parts)), "%")
    df = pd.DataFrame(rows)
    atomic.write_text(out_csv, df.to_csv(index=False))
    md = ["# Ground-truth accuracy on the simulated rig", "",
          "Errors of every estimated quantity against the simulator's hidden truth.", "",
          "| quantity | scope | value | unit | target | met |", "|---|---|---:|---|---:|---|"]
    for r in rows:
        tgt = "" if r["target"] is None else f"{r['target']:g}"
        met = "" if r["met"] is None else ("yes" if r["met"] else "**no**")
        md.append(f"| {r['quantity']} | {r['scope']} | {r['value']:.3f} | {r['unit']} | {tgt} | {met} |")
    atomic.write_text(out_md, "\n".join(md) + "\n")
    return df


def marker_patch_errors(markers_npz, truth_frames_npz, correction: dict) -> dict:
    """Patch RMSE (mm) against the marker-free depth, before and after marker removal and with
    Telea inpainting, over the truth's artefact pixels that lie in the windows of the markers the
    pipeline found visible: ``object`` = pixels on the rendered object (what the method corrects),
    ``object_surface`` = those of them whose marker-free measurement is a surface sample (not a
    mix of two surfaces: a flying pixel, a moving edge), ``all`` = every such pixel (background
    ones stay as measured). Depths are compared after the depth
    correction, which both sides share. ``*_missing_pct``: share of the scope's pixels left
    without depth (the marker-free measurement has one there)."""
    from .calibration import apply_depth_correction

    m = np.load(markers_npz)
    tp = np.load(truth_frames_npz)["marker_patches"]
    def key(f, v, u):  # one integer per (frame, row, column); rows and columns < 2^16
        return (np.asarray(f, np.int64) << 32) | (np.asarray(v, np.int64) << 16) | np.asarray(u, np.int64)

    mine = key(m["frame"], m["v"], m["u"])
    order = np.argsort(mine, kind="stable")
    t = tp[tp[:, 4] > 0]
    want = key(t[:, 0], t[:, 2], t[:, 3])
    pos = np.clip(np.searchsorted(mine[order], want), 0, max(0, len(mine) - 1))
    found = mine[order][pos] == want if len(mine) else np.zeros(len(want), bool)
    out = {"n_truth_pixels": int((tp[:, 4] > 0).sum()), "n_in_windows": int(found.sum())}
    if not found.any():
        return out
    k = order[pos[found]]
    clean = apply_depth_correction(mm_to_m(t[found, 4]), correction)
    on = m["on_object"][k]
    # the marker-free measurement itself mixes two surfaces there (a flying pixel at a depth step,
    # a moving edge): a random mix no method restores, scored apart
    mixed = t[found, 6].astype(bool) if t.shape[1] > 6 else np.zeros(len(k), bool)
    out["mixed_share_of_object_pct"] = float(100.0 * mixed[on].mean()) if on.any() else None
    for name in ("before", "ours", "telea"):
        x = m[f"{name}_m"][k]
        for scope, sel in (("object", on), ("object_surface", on & ~mixed), ("all", np.ones(len(k), bool))):
            ok = sel & (x > 0)
            out[f"{name}_{scope}_rmse_mm"] = float(m_to_mm(np.sqrt(np.mean((x[ok] - clean[ok]) ** 2)))) if ok.any() else None
            out[f"{name}_{scope}_missing_pct"] = float(100.0 * np.mean(x[sel] <= 0)) if sel.any() else None
    out["corrected_share_of_object_px_pct"] = float(100.0 * m["corrected_px"].sum() / max(1, m["object_px"].sum()))
    return out


def marker_report(markers_npzs, truth_dirs, depth_json, out_csv, out_md) -> pd.DataFrame:
    """Per sequence and overall: share of object pixels corrected (paper: 3.4 %) and patch RMSE
    against the marker-free depth before and after removal (paper: 139.8 mm -> 4.7 mm), next to
    Telea inpainting of the same pixels."""
    correction = read_json(depth_json)
    rows = []
    for m, t in zip(markers_npzs, truth_dirs):
        name = Path(t).name
        rows.append({"sequence": name, **marker_patch_errors(m, Path(t) / "frames.npz", correction)})
    df = pd.DataFrame(rows)
    cols = [c for c in df.columns if c.endswith("_rmse_mm") or c.endswith("_pct")]
    total = {"sequence": "all (median over sequences)", **{c: float(df[c].median()) for c in cols}}
    df = pd.concat([df, pd.DataFrame([total])], ignore_index=True)
    atomic.write_text(out_csv, df.to_csv(index=False))
    t = total
    md = ["# Marker removal", "",
          "Patch RMSE against the marker-free depth on the simulated rig (artefact pixels of visible markers, "
          "after the depth correction). `object pixels`: pixels on the object, which the method corrects; `surface "
          "samples only`: those where the marker-free measurement does not mix two surfaces (flying pixels at depth "
          "steps and edges moving during the depth integration are "
          f"{t['mixed_share_of_object_pct']:.1f} % of the object pixels: a random mix no method restores); `all`: "
          "background pixels of the patches too, which it leaves as measured.", "",
          "| | before | ours (render + noise) | Telea inpainting | paper before -> after |", "|---|---:|---:|---:|---:|",
          f"| patch RMSE, object pixels (mm) | {t['before_object_rmse_mm']:.1f} | {t['ours_object_rmse_mm']:.1f} | "
          f"{t['telea_object_rmse_mm']:.1f} | 139.8 -> 4.7 |",
          f"| patch RMSE, object pixels, surface samples only (mm) | {t['before_object_surface_rmse_mm']:.1f} | "
          f"{t['ours_object_surface_rmse_mm']:.1f} | {t['telea_object_surface_rmse_mm']:.1f} | |",
          f"| patch RMSE, all patch pixels (mm) | {t['before_all_rmse_mm']:.1f} | {t['ours_all_rmse_mm']:.1f} | "
          f"{t['telea_all_rmse_mm']:.1f} | |",
          f"| missing pixels in patches, object (%) | {t['before_object_missing_pct']:.1f} | {t['ours_object_missing_pct']:.1f} | "
          f"{t['telea_object_missing_pct']:.1f} | |",
          "", f"Share of object pixels corrected: {t['corrected_share_of_object_px_pct']:.1f} % (paper: 3.4 %).",
          "", "Medians over the sequences; per-sequence values are in markers.csv. Per scenario:", "",
          "| scenario | sequences | patch RMSE, object (mm) | surface samples only (mm) | missing, object (%) | corrected share (%) |",
          "|---|---:|---:|---:|---:|---:|"]
    scen = df["sequence"].str.split("-", n=1).str[1].str.split("_").str[0]
    for sc, g in df[:-1].groupby(scen[:-1], sort=False):
        md.append(f"| {sc} | {len(g)} | {g['ours_object_rmse_mm'].median():.1f} | "
                  f"{g['ours_object_surface_rmse_mm'].median():.1f} | {g['ours_object_missing_pct'].median():.1f} | "
                  f"{g['corrected_share_of_object_px_pct'].median():.1f} |")
    atomic.write_text(out_md, "\n".join(md) + "\n")
    return df
