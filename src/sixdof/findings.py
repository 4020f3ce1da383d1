"""The paper's findings (Garon et al. 2018, sec. 5), each checked against a run's own tables.

Every check reads Table 3 (:func:`sixdof.tables.table3`, one row per tracker) or Table 2
(:func:`sixdof.tables.table2`) and returns ``holds`` (True, False, or None when the run lacks
the rows or columns it needs) with the numbers it compared. Nothing is hard-coded: a run whose
tables say otherwise reports that the finding does not hold.

1. Raising Dr raises the rotation error at 45-60 % occlusion (Table 2 (b)): the error at the
   largest Dr exceeds the error at the smallest, at 45 % and at 60 %.
2. Raising Dt raises the stability translation error (Table 2 (a)): the mean over the three
   stability kinds of the jitter at the largest Dt exceeds that at the smallest.
3. The object-specific network beats Garon and Lalonde 2017 and Tan et al. 2015 at 45 % occlusion
   and above: lower median error than both, in mm and in degrees, at 45, 60 and 75 %.
4. The generic network is close to Garon and Lalonde 2017: over the occlusion and interaction
   columns both report, the geometric mean of the ratio generic / garon2017 lies within
   ``[1 / CLOSE_FACTOR, CLOSE_FACTOR]``, in mm and in degrees.
5. The multi-object network is worse than the object-specific one in translation: higher error in
   most (more than half) of the occlusion and interaction mm columns both report.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

CLOSE_FACTOR = 1.5
HIGH_OCCLUSION = (45, 60, 75)


def _row(t3: pd.DataFrame, tracker: str):
    t = t3.set_index("tracker") if "tracker" in t3.columns else t3
    return t.loc[tracker] if tracker in t.index else None


def _cols(t3: pd.DataFrame, prefixes) -> list:
    return [c for c in t3.columns if c.startswith(tuple(prefixes))]


def _result(finding: str, holds, evidence: str) -> dict:
    return {"finding": finding, "holds": holds, "evidence": evidence}


def dr_raises_rotation_error_under_occlusion(t2: pd.DataFrame) -> dict:
    name = "Raising Dr raises the rotation error at 45-60 % occlusion (Table 2 b)"
    b = t2[t2.part == "b"].sort_values("value") if len(t2) and "part" in t2 else t2.iloc[0:0]
    cols = [c for c in ("occlusion_45", "occlusion_60") if c in b]
    if len(b) < 2 or len(cols) < 2:
        return _result(name, None, "the run's Table 2 has fewer than two Dr values or no 45/60 % columns")
    lo, hi = b.iloc[0], b.iloc[-1]
    vals = [(c, float(lo[c]), float(hi[c])) for c in cols]
    if not all(np.isfinite([a for _, a, _ in vals] + [z for *_, z in vals])):
        return _result(name, None, "empty cells")
    holds = all(z > a for _, a, z in vals)
    ev = "; ".join(f"{c.split('_')[1]} %: {a:.2f} deg at Dr {lo['value']:g} -> {z:.2f} deg at Dr {hi['value']:g}"
                   for c, a, z in vals)
    return _result(name, holds, ev)


def dt_raises_stability_translation_error(t2: pd.DataFrame) -> dict:
    name = "Raising Dt raises the stability translation error (Table 2 a)"
    a = t2[t2.part == "a"].sort_values("value") if len(t2) and "part" in t2 else t2.iloc[0:0]
    cols = [c for c in ("stability_near", "stability_far", "stability_occluded") if c in a]
    if len(a) < 2 or not cols:
        return _result(name, None, "the run's Table 2 has fewer than two Dt values or no stability columns")
    lo, hi = a.iloc[0], a.iloc[-1]
    m_lo, m_hi = float(np.nanmean(lo[cols].astype(float))), float(np.nanmean(hi[cols].astype(float)))
    if not np.isfinite([m_lo, m_hi]).all():
        return _result(name, None, "empty cells")
    return _result(name, m_hi > m_lo, f"mean jitter {m_lo:.2f} mm at Dt {lo['value']:g} mm -> {m_hi:.2f} mm at "
                                      f"Dt {hi['value']:g} mm")


def specific_beats_baselines_under_occlusion(t3: pd.DataFrame) -> dict:
    name = "Ours specific beats Garon and Lalonde 2017 and Tan et al. 2015 at 45 % occlusion and above"
    spec, baselines = _row(t3, "specific"), {b: _row(t3, b) for b in ("garon2017", "tan2015")}
    baselines = {k: v for k, v in baselines.items() if v is not None}
    cols = [f"occlusion_{u}_{p}" for u in ("mm", "deg") for p in HIGH_OCCLUSION]
    cols = [c for c in cols if c in t3.columns]
    if spec is None or not baselines or not cols:
        return _result(name, None, "the run lacks the specific row, both baselines or the occlusion columns")
    wins, total, parts = 0, 0, []
    for c in cols:
        best = min(float(b[c]) for b in baselines.values())
        s = float(spec[c])
        if not np.isfinite([s, best]).all():
            continue
        total += 1
        wins += s < best
        parts.append(f"{c.split('_', 1)[1]}: {s:.2f} vs {best:.2f}")
    if not total:
        return _result(name, None, "empty cells")
    return _result(name, wins == total, f"lower in {wins} of {total} columns (specific vs the better baseline): "
                                        + "; ".join(parts))


def generic_close_to_garon(t3: pd.DataFrame, factor: float = CLOSE_FACTOR) -> dict:
    name = f"Ours generic is close to Garon and Lalonde 2017 (geometric-mean ratio within x{factor:g})"
    gen, gar = _row(t3, "generic"), _row(t3, "garon2017")
    if gen is None or gar is None:
        return _result(name, None, "the run lacks the generic or the garon2017 row")
    out, holds = [], True
    for unit in ("mm", "deg"):
        cols = [c for c in _cols(t3, (f"occlusion_{unit}_", f"interaction_{unit}_"))
                if np.isfinite(float(gen[c])) and np.isfinite(float(gar[c])) and float(gar[c]) > 0 and float(gen[c]) > 0]
        if not cols:
            return _result(name, None, f"no {unit} column both report")
        ratio = float(np.exp(np.mean([np.log(float(gen[c]) / float(gar[c])) for c in cols])))
        holds &= 1.0 / factor <= ratio <= factor
        out.append(f"{unit}: generic / garon2017 = {ratio:.2f} over {len(cols)} columns")
    return _result(name, holds, "; ".join(out))


def multi_worse_than_specific_in_translation(t3: pd.DataFrame) -> dict:
    name = "Ours multi-object is worse than Ours specific in translation"
    multi, spec = _row(t3, "multi"), _row(t3, "specific")
    if multi is None or spec is None:
        return _result(name, None, "the run lacks the multi or the specific row")
    cols = [c for c in _cols(t3, ("occlusion_mm_", "interaction_mm_"))
            if np.isfinite(float(multi[c])) and np.isfinite(float(spec[c]))]
    if not cols:
        return _result(name, None, "no mm column both report")
    worse = sum(float(multi[c]) > float(spec[c]) for c in cols)
    med = np.median([float(multi[c]) - float(spec[c]) for c in cols])
    return _result(name, worse > len(cols) / 2, f"multi higher in {worse} of {len(cols)} mm columns "
                                               f"(median difference {med:+.2f} mm)")


def findings(t3: pd.DataFrame, t2: pd.DataFrame) -> list:
    """Every finding of the module docstring, in its order."""
    return [dr_raises_rotation_error_under_occlusion(t2), dt_raises_stability_translation_error(t2),
            specific_beats_baselines_under_occlusion(t3), generic_close_to_garon(t3),
            multi_worse_than_specific_in_translation(t3)]


def render_findings(results: list) -> str:
    """Markdown: one line per finding, its verdict and the numbers behind it."""
    word = {True: "supported", False: "**not supported**", None: "not testable on this run"}
    lines = ["# The paper's findings, checked on this run's tables", ""]
    lines += [f"{k}. {r['finding']}: {word[r['holds']]}. {r['evidence']}." for k, r in enumerate(results, 1)]
    n = sum(r["holds"] is True for r in results)
    lines += ["", f"{n} of {len(results)} findings supported by this run's Tables 2 and 3."]
    return "\n".join(lines) + "\n"
