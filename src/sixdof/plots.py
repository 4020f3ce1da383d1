"""Figures of the evaluation, from the per-frame score rows (:func:`sixdof.tables.score_sequences`):
error against the occlusion percentage, error against the ground-truth speed, and the stability
jitter distributions. Each figure has a translation (mm) and a rotation (degrees) panel."""
from __future__ import annotations

import numpy as np
import pandas as pd

from .metrics import binned_medians
from .tables import OCCLUSION_LEVELS, SPEED_EDGES_DEG, SPEED_EDGES_MM


def _figure(ncols: int = 2, width: float = 10.0, height: float = 3.6):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width, height), dpi=100)
    return plt, fig, axes


def _save(plt, fig, out_png) -> None:
    from . import atomic

    fig.tight_layout()
    with atomic.atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def _error_axes(axes, xlabels) -> None:
    """Labels, symmetric-log y axis and grid of a (translation, rotation) error figure."""
    for ax, xl, yl in zip(axes, xlabels, ("translation error (mm)", "rotation error (degrees)")):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7)


def error_vs_occlusion(rows: pd.DataFrame, labels: dict, out_png) -> None:
    """Median error per occlusion percentage (h and v merged, resets dropped), a line per tracker."""
    plt, fig, axes = _figure()
    oc = rows[rows.scenario == "occlusion"]
    for tracker, g in oc.groupby("tracker", sort=False):
        for ax, unit in zip(axes, ("mm", "deg")):
            med = [np.median(g.loc[g.occlusion_percent == p, unit]) if (g.occlusion_percent == p).any() else np.nan
                   for p in OCCLUSION_LEVELS]
            ax.plot(OCCLUSION_LEVELS, med, "o-", label=labels.get(tracker, tracker))
    _error_axes(axes, ("occlusion (%)", "occlusion (%)"))
    fig.suptitle("Occlusion scenario: median error against occlusion")
    _save(plt, fig, out_png)


def error_vs_speed(rows: pd.DataFrame, labels: dict, out_png) -> None:
    """Median error per ground-truth speed bin (Table 3's bins; free-hard left out)."""
    plt, fig, axes = _figure()
    it = rows[(rows.scenario == "interaction")]
    it = it[it.get("motion") != "hard"] if "motion" in it else it
    for tracker, g in it.groupby("tracker", sort=False):
        for ax, unit, key, edges in ((axes[0], "mm", "speed_mm", SPEED_EDGES_MM),
                                     (axes[1], "deg", "speed_deg", SPEED_EDGES_DEG)):
            med, _ = binned_medians(g[unit], g[key], edges)
            ax.plot(0.5 * (edges[:-1] + edges[1:]), med, "o-", label=labels.get(tracker, tracker))
    _error_axes(axes, ("ground-truth speed (mm/frame)", "ground-truth speed (degrees/frame)"))
    fig.suptitle("Interaction scenario: median error against speed")
    _save(plt, fig, out_png)


def jitter_distributions(rows: pd.DataFrame, labels: dict, out_png) -> None:
    """Box plots of the stability jitter (frames > 20) per tracker and kind (near, far, occluded)."""
    plt, fig, axes = _figure(width=12.0, height=4.2)
    st = rows[rows.scenario == "stability"]
    trackers = list(dict.fromkeys(st.tracker))
    kinds = ("near", "far", "occluded")
    for ax, unit, name in ((axes[0], "mm", "jitter (mm/frame)"), (axes[1], "deg", "jitter (degrees/frame)")):
        data, pos, ticks = [], [], []
        for k, tracker in enumerate(trackers):
            for j, kind in enumerate(kinds):
                v = st.loc[(st.tracker == tracker) & (st.kind == kind), unit].to_numpy(np.float64)
                v = v[np.isfinite(v)]
                if len(v):  # a kind without scored frames gets no box
                    data.append(list(v))
                    pos.append(k * (len(kinds) + 1) + j)
            ticks.append(k * (len(kinds) + 1) + 1)
        if data:
            bp = ax.boxplot(data, positions=pos, widths=0.8, showfliers=False, patch_artist=True)
            for b, p in zip(bp["boxes"], pos):
                b.set_facecolor(("C0", "C1", "C2")[p % (len(kinds) + 1)])
        else:
            ax.text(0.5, 0.5, "no scored stability frames (sequences shorter than 21 frames)", ha="center",
                    transform=ax.transAxes, fontsize=8)
        ax.set_xticks(ticks, [labels.get(t, t) for t in trackers], rotation=30, ha="right", fontsize=7)
        ax.set_ylabel(name)
        ax.set_yscale("symlog", linthresh=0.1)
        ax.grid(alpha=0.3, axis="y")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in ("C0", "C1", "C2")]
    axes[1].legend(handles, kinds, fontsize=7)
    fig.suptitle("Stability scenario: jitter distributions")
    _save(plt, fig, out_png)


def write_plots(score_paths, labels: dict, occlusion_png, speed_png, jitter_png) -> None:
    """The three figures from per-tracker score files."""
    from .tables import read_scores

    rows = read_scores(score_paths)
    rows = rows[rows.tracker != "ground_truth"]  # zero everywhere: nothing to see on a log axis
    error_vs_occlusion(rows, labels, occlusion_png)
    error_vs_speed(rows, labels, speed_png)
    jitter_distributions(rows, labels, jitter_png)
