"""Trackers: the interface and the sanity trackers (:mod:`.base`), the render-and-compare
trackers (:mod:`.render_compare`: the deep tracker, ICP) and Tan et al. 2015
(:mod:`.tan2015`). ``from sixdof.trackers import Tracker`` is all a new tracker needs
(docs/tracking.md); the others load their heavy dependencies when imported."""
from .base import BUILTIN, Frame, GroundTruthTracker, StaticTracker, Tracker, load_tracker

__all__ = ["BUILTIN", "Frame", "GroundTruthTracker", "StaticTracker", "Tracker", "load_tracker"]
