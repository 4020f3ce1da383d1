"""The paper's findings computed from constructed tables that make each hold and fail."""
import numpy as np
import pandas as pd
import pytest

from sixdof import findings as F

OCC = (0, 15, 30, 45, 60, 75)
BINS = ("(0,12.5]", "(12.5,25]")


def t3_of(**rows):
    """Table 3 rows: tracker -> (occlusion mm, occlusion deg, interaction mm) scalars or lists."""
    out = []
    for name, (mm, deg, it) in rows.items():
        r = {"tracker": name}
        for k, p in enumerate(OCC):
            r[f"occlusion_mm_{p}"] = mm[k] if np.ndim(mm) else mm
            r[f"occlusion_deg_{p}"] = deg[k] if np.ndim(deg) else deg
        for k, b in enumerate(BINS):
            r[f"interaction_mm_{b}"] = it[k] if np.ndim(it) else it
            r[f"interaction_deg_{b}"] = deg[k] if np.ndim(deg) else deg
        out.append(r)
    return pd.DataFrame(out)


def t2_of(dt_jitter, dr_occ):
    """Table 2: part a rows (Dt -> stability jitter), part b rows (Dr -> 45/60 % rotation error)."""
    rows = [{"part": "a", "value": dt, "stability_near": j, "stability_far": j, "stability_occluded": j}
            for dt, j in dt_jitter.items()]
    rows += [{"part": "b", "value": dr, "occlusion_45": e45, "occlusion_60": e60} for dr, (e45, e60) in dr_occ.items()]
    return pd.DataFrame(rows)


def test_table2_findings_hold_and_fail():
    holds = t2_of({10: 0.5, 30: 0.9}, {15: (4.0, 6.0), 25: (5.0, 7.5)})
    assert F.dt_raises_stability_translation_error(holds)["holds"] is True
    assert F.dr_raises_rotation_error_under_occlusion(holds)["holds"] is True
    fails = t2_of({10: 0.9, 30: 0.5}, {15: (4.0, 6.0), 25: (5.0, 5.5)})   # 60 % goes down
    assert F.dt_raises_stability_translation_error(fails)["holds"] is False
    assert F.dr_raises_rotation_error_under_occlusion(fails)["holds"] is False
    assert F.dr_raises_rotation_error_under_occlusion(t2_of({10: 1.0}, {15: (1, 1)}))["holds"] is None


def test_specific_against_the_baselines():
    ok = t3_of(specific=(10.0, 5.0, 9.0), garon2017=(20.0, 9.0, 12.0), tan2015=([5, 5, 5, 30, 40, 50], 6.0, 30.0))
    r = F.specific_beats_baselines_under_occlusion(ok)
    assert r["holds"] is True and "lower in 6 of 6" in r["evidence"]
    # Tan better in translation at 45 %: does not hold
    bad = t3_of(specific=(10.0, 5.0, 9.0), garon2017=(20.0, 9.0, 12.0), tan2015=([5, 5, 5, 8, 40, 50], 6.0, 30.0))
    assert F.specific_beats_baselines_under_occlusion(bad)["holds"] is False
    assert F.specific_beats_baselines_under_occlusion(t3_of(garon2017=(1.0, 1.0, 1.0)))["holds"] is None


@pytest.mark.parametrize("scale, holds", [(1.2, True), (0.8, True), (2.0, False), (0.4, False)])
def test_generic_close_to_garon(scale, holds):
    t = t3_of(garon2017=(20.0, 8.0, 15.0), generic=(20.0 * scale, 8.0 * scale, 15.0 * scale))
    assert F.generic_close_to_garon(t)["holds"] is holds


def test_multi_worse_in_translation():
    assert F.multi_worse_than_specific_in_translation(t3_of(specific=(10.0, 5.0, 9.0), multi=(12.0, 4.0, 11.0)))["holds"]
    assert not F.multi_worse_than_specific_in_translation(t3_of(specific=(10.0, 5.0, 9.0), multi=(8.0, 6.0, 7.0)))["holds"]


def test_render_counts_the_supported_findings():
    t3 = t3_of(specific=(10.0, 5.0, 9.0), garon2017=(20.0, 9.0, 12.0), tan2015=(30.0, 9.0, 30.0),
               generic=(22.0, 9.5, 13.0), multi=(12.0, 6.0, 11.0))
    t2 = t2_of({10: 0.5, 30: 0.9}, {15: (4.0, 6.0), 25: (3.0, 7.5)})
    res = F.findings(t3, t2)
    assert [r["holds"] for r in res] == [False, True, True, True, True]
    md = F.render_findings(res)
    assert "4 of 5 findings supported" in md and "**not supported**" in md
