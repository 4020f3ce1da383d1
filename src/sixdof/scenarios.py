"""The paper's 27 sequences per object: names, scenario and parameters (the one home of them).

- stability: ``stability_{near,far,occluded}_{1..4}``: a static object, four viewpoints at
  0.8 m (near), 1.5 m (far) and 0.8 m with distractors in front (occluded);
- occlusion: ``occlusion_0`` and ``occlusion_{h,v}_{15,30,45,60,75}``: the object on a turntable
  at 1.2 m behind a static panel hiding that percentage of the object's largest dimension,
  entering horizontally (h) or vertically (v);
- interaction: ``interaction_{translation,rotation,full,hard}``: the object held and moved by a
  hand: translation only, rotation only, free at slow speed, free at high speed.
"""
from __future__ import annotations

import re

STABILITY_KINDS = ("near", "far", "occluded")
STABILITY_VIEWPOINTS = (1, 2, 3, 4)
STABILITY_DISTANCE_M = {"near": 0.8, "far": 1.5, "occluded": 0.8}
OCCLUSION_PERCENTS = (15, 30, 45, 60, 75)
OCCLUSION_DISTANCE_M = 1.2
INTERACTION_KINDS = ("translation", "rotation", "full", "hard")
SCENARIOS = ("stability", "occlusion", "interaction")


def sequence_names(scenarios=SCENARIOS) -> list[str]:
    """The paper's sequence names, in the paper's order, for the chosen scenarios."""
    names = []
    if "stability" in scenarios:
        names += [f"stability_{k}_{i}" for k in STABILITY_KINDS for i in STABILITY_VIEWPOINTS]
    if "occlusion" in scenarios:
        names += ["occlusion_0"] + [f"occlusion_{o}_{p}" for o in ("h", "v") for p in OCCLUSION_PERCENTS]
    if "interaction" in scenarios:
        names += [f"interaction_{k}" for k in INTERACTION_KINDS]
    return names


SEQUENCE_PATTERN = (r"stability_(near|far|occluded)_[1-4]|occlusion_0|occlusion_[hv]_(15|30|45|60|75)"
                    r"|interaction_(translation|rotation|full|hard)")


def parse_sequence(name: str) -> dict:
    """``{'scenario': ..., 'params': {...}}`` of a sequence name; ``ValueError`` for a foreign name."""
    if not re.fullmatch(SEQUENCE_PATTERN, name):
        raise ValueError(f"{name!r} is not one of the paper's sequence names")
    parts = name.split("_")
    if parts[0] == "stability":
        kind = parts[1]
        return {"scenario": "stability", "params": {
            "kind": kind, "viewpoint": int(parts[2]), "distance_m": STABILITY_DISTANCE_M[kind],
            "distractors": kind == "occluded"}}
    if parts[0] == "occlusion":
        if name == "occlusion_0":
            return {"scenario": "occlusion", "params": {"orientation": "none", "occlusion_percent": 0,
                                                         "distance_m": OCCLUSION_DISTANCE_M}}
        return {"scenario": "occlusion", "params": {"orientation": parts[1], "occlusion_percent": int(parts[2]),
                                                     "distance_m": OCCLUSION_DISTANCE_M}}
    return {"scenario": "interaction", "params": {"motion": parts[1]}}
