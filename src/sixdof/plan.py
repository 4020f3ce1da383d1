"""The plan of a run, cheap to compute: the names of the capture sessions, the pair stores, the
models and the trackers a config asks for, and the patterns that constrain them. The Snakefile
builds its DAG from this module, so it imports only the standard library (and
:mod:`sixdof.scenarios`): parsing the workflow never loads torch, OpenGL or the image stack.
"""
from __future__ import annotations

import re
from pathlib import Path

from .scenarios import parse_sequence

# wildcard patterns of the workflow (rules/common.smk)
DATASET_PATTERN = r"[a-z][a-z0-9_]{0,63}-(paper|release|uniform2017)-dt[0-9]+-dr[0-9]+"
MODEL_PATTERN = r"[a-z][a-z0-9_]{0,127}"


# ------------------------------------------------------------------------- capture sessions
def calibration_sessions(n_pivot: int = 4) -> list[str]:
    """The rig's calibration sessions: the probe on each of ``n_pivot`` board corners, the
    checkerboard, the depth target and the empty rig."""
    return [f"calib_pivot_{k}" for k in range(n_pivot)] + ["calib_checkerboard", "calib_depth_target", "calib_background"]


def object_session_suffixes(sequences) -> list[str]:
    """What follows ``<object>-`` in the names of one object's sessions: its object calibration,
    then its sequences."""
    return ["objcal"] + list(sequences)


def session_names(objects, sequences, n_pivot: int = 4) -> list[str]:
    """Every capture session: :func:`calibration_sessions`, then each object's
    (:func:`object_session_suffixes`)."""
    return calibration_sessions(n_pivot) + [f"{o}-{s}" for o in objects for s in object_session_suffixes(sequences)]


def parse_session(name: str) -> dict:
    if name.startswith("calib_pivot_"):
        return {"kind": "pivot", "corner": int(name.rsplit("_", 1)[1])}
    if name in ("calib_checkerboard", "calib_depth_target", "calib_background"):
        return {"kind": name[len("calib_"):]}
    obj, _, seq = name.partition("-")
    if not obj or not seq:
        raise ValueError(f"{name!r} is not a session name")
    if seq == "objcal":
        return {"kind": "objcal", "object": obj}
    return {"kind": "sequence", "object": obj, "sequence": seq, **parse_sequence(seq)}


# ---------------------------------------------------------------------- the authors' release
def release_sequences(release_dir, pattern: str) -> list[tuple[str, str]]:
    """``(object, sequence)`` of every ``{object}_{sequence}`` folder of a release whose sequence
    name matches ``pattern`` (the paper's names)."""
    out = []
    for d in sorted(Path(release_dir).iterdir()) if Path(release_dir).is_dir() else []:
        m = re.fullmatch(rf"([a-z][a-z0-9_]*?)_({pattern})", d.name)
        if d.is_dir() and m:
            out.append((m.group(1), m.group(2)))
    return out


# ------------------------------------------------------------------ pair stores and models
def dataset_name(object_id: str, sampler: str, dt_mm: int, dr_deg: int) -> str:
    """``<object>-<sampler>-dt<mm>-dr<deg>``: one pair store per object and sampling setting."""
    return f"{object_id}-{sampler}-dt{int(dt_mm)}-dr{int(dr_deg)}"


def parse_dataset_name(name: str) -> dict:
    try:
        obj, sampler, dt, dr = name.split("-")
        return {"object": obj, "sampler": sampler, "dt_mm": int(dt[2:]), "dr_deg": int(dr[2:])}
    except ValueError:
        raise ValueError(f"{name!r} is not a dataset name <object>-<sampler>-dt<mm>-dr<deg>") from None


def saved_model_setting(model_json: dict) -> tuple:
    """``(sampler, Dt mm, Dr deg)`` of the pairs a saved model was trained on, from its
    ``model.json`` (``sampler``, ``dt_m`` in metres, ``dr_deg``): the setting of the pair store a
    model the run uses as it is (``use``, the pretrained generic model) is scored on, whatever the
    run's own ``synth`` setting is."""
    from .units import m_to_mm  # numpy: imported only when called

    return str(model_json["sampler"]), int(round(float(m_to_mm(model_json["dt_m"])))), int(round(float(model_json["dr_deg"])))


def closed_loop_dataset(entry: dict, object_id: str) -> str:
    """The pair store (dataset name) a model's closed loop scores it on for ``object_id``: the
    object's store with the model's sampler, Dt and Dr. For a model the run uses as it is
    (``use``: the pretrained generic), those it was trained on, read from its ``model.json``
    (:func:`saved_model_setting`), not the run's ``synth`` setting."""
    if entry.get("use"):
        from .formats import read_json  # only when a model is used as it is

        sampler, dt_mm, dr_deg = saved_model_setting(read_json(Path(entry["use"]) / "model.json"))
    else:
        d = parse_dataset_name(entry["datasets"][0])
        sampler, dt_mm, dr_deg = d["sampler"], d["dt_mm"], d["dr_deg"]
    return dataset_name(object_id, sampler, dt_mm, dr_deg)


def dataset_spec(name: str, synth_cfg: dict) -> dict:
    """The :class:`sixdof.synth.PairSpec` fields of one pair store: its name fixes the sampler,
    Dt (mm in the name, metres here) and Dr; the ``synth`` config section the rest."""
    from .units import mm_to_m  # numpy: imported only when called

    d, s = parse_dataset_name(name), synth_cfg
    return {"crop_px": s["crop_px"], "dt_m": mm_to_m(d["dt_mm"]), "dr_deg": float(d["dr_deg"]), "sampler": d["sampler"],
            "margin": s["margin"], "radius_m": list(s["radius_m"]), "augment": dict(s["augment"])}


# the hand-sprite bank of the fine-tuning hands (rule synth_hands, sixdof.synth.hand_sprite_bank)
HAND_BANK = "results/synth/hands.npz"


def model_plan(models_cfg: dict, synth_cfg: dict, train_cfg: dict, benchmark: list, others: list) -> dict:
    """Every model to train: name -> ``{"datasets": [...], "network": {...}, "lr": ..., "role": ...}``.

    - ``specific_<o>``: object o alone (the paper's object-specific networks);
    - ``multi``: the benchmark objects and the others (fine-tuned: see below); ``generic``: the
      others only;
    - ``loo_<o>``: every object except o (leave-one-out generic);
    - ``sweep_dt<mm>_dr<deg>_<o>``: Table 2, Dt and Dr varied one at a time, the other at its
      lowest value;
    - ``garon2017_<o>``: the 2017 network and sampler;
    - ``garon2017_generic`` (``models.garon2017.generic``): the 2017 network and sampler on the
      others only, the pretrained start of the ``garon2017_<o>`` models (config/pretrain_garon2017.yaml).
    Models share per-object stores, so adding an object reruns only the models that see it.

    Each model's ``max_pairs_per_epoch`` is ``train.max_pairs_per_epoch`` (None: every pair).

    With ``train.init: pretrained``, ``specific``, ``multi``, ``loo`` and ``sweep`` models carry
    ``init`` = ``train.pretrained`` (they are fine-tuned from it, at ``train.finetune_lr``, with
    ``occluder`` = ``train.finetune_occluder`` and ``hands`` = ``train.finetune_hands`` with the
    sprite bank :data:`HAND_BANK` when their probability is above 0), and ``generic`` carries
    ``use`` = ``train.pretrained``: it is not trained by this run (:func:`model_dir`). The
    fine-tuned ``multi`` trains on the benchmark objects only (the others are what the pretrained
    model learnt) and its epoch cap counts per object (``train.max_pairs_per_epoch`` times the
    benchmark objects), so that each object gets the fine-tuning it gets in its specific model.
    ``loo_<o>`` keeps the others: it stands for an object it never saw, and fine-tuned on the two
    other benchmark objects alone it lost that object (docs/training_pairs.md). A ``sweep`` model
    is fine-tuned as the specific model of its object is, with its own Dt and Dr: trained from
    random weights on the run's few thousand pairs, every sweep model had lost to the Static
    sanity tracker in most of Table 2's occlusion columns (docs/training_pairs.md).

    With ``train.init: scratch``, the ``specific``, ``multi``, ``generic`` and ``loo`` models carry
    ``occluder`` = ``train.occluder`` and ``hands`` = ``train.hands`` (the straight-edged occluder
    and the holding hands of models trained from random weights; off by default; both were
    measured and rejected for the pretrained generic model: docs/training_pairs.md) when their
    probability is above 0; the Table 2 sweep and the 2017 baseline keep the paper's
    recipe.

    The 2017 baseline ``garon2017_<o>`` is fine-tuned as the specific models are (``init`` =
    ``models.garon2017.pretrained``, ``train.finetune_lr``, the fine-tuning occluder and hands)
    where ``train.init`` is ``pretrained`` and ``models.garon2017.pretrained`` names a pretrained
    model of its network; else it is trained from random weights at ``models.garon2017.lr``
    (trained so on the default run's 8,100 samples, its network learnt no rotation:
    docs/tracking.md, "A pretrained start for the 2017 baseline")."""
    s = synth_cfg
    base = (s["sampler"], s["dt_mm"], s["dr_deg"])
    net = {"architecture": train_cfg["architecture"], "width": train_cfg["width"]}
    plan = {}

    pretrained = train_cfg.get("pretrained") if train_cfg.get("init", "scratch") == "pretrained" else None

    cap = train_cfg.get("max_pairs_per_epoch")

    def add_hands(name, key):
        """The holding hands of ``train.<key>`` on model ``name``, when their probability is above 0."""
        hands = train_cfg.get(key) or {}
        if hands.get("probability", 0) > 0:
            plan[name]["hands"] = {"bank": HAND_BANK, "probability": hands["probability"],
                                   "palm_mm": list(hands["palm_mm"])}

    def add_occluder(name, key):
        """The straight-edged occluder of ``train.<key>`` on model ``name``, when its probability is above 0."""
        occluder = train_cfg.get(key) or {}
        if occluder.get("probability", 0) > 0:
            plan[name]["occluder"] = dict(occluder)

    def add(name, objects, setting=base, network=net, lr=train_cfg["lr"], role=""):
        per_object = bool(pretrained) and role in ("specific", "multi")
        if per_object:
            objects = [o for o in objects if o in benchmark]
        plan[name] = {"datasets": [dataset_name(o, *setting) for o in objects], "network": dict(network), "lr": lr,
                      "role": role, "objects": list(objects),
                      "max_pairs_per_epoch": cap * len(objects) if per_object and cap else cap}
        if pretrained and role in ("specific", "multi", "loo", "sweep"):
            plan[name].update(init=pretrained, lr=train_cfg["finetune_lr"])
            add_occluder(name, "finetune_occluder")
            add_hands(name, "finetune_hands")
        if pretrained and role == "generic":
            plan[name]["use"] = pretrained
        if not pretrained and role in ("specific", "multi", "generic", "loo"):
            add_occluder(name, "occluder")
            add_hands(name, "hands")

    if models_cfg["specific"]:
        for o in benchmark:
            add(f"specific_{o}", [o], role="specific")
    if models_cfg["multi"]:
        add("multi", benchmark + others, role="multi")
    if models_cfg["generic"] and others:
        add("generic", others, role="generic")
    if models_cfg["loo"]:
        for o in benchmark:
            add(f"loo_{o}", [x for x in benchmark + others if x != o], role="loo")
    sw = models_cfg.get("sweep") or {}
    sweep_objects = benchmark if sw.get("objects") == "benchmark" else list(sw.get("objects") or [])
    unknown = sorted(set(sweep_objects) - set(benchmark + others))
    if unknown:
        raise ValueError(f"models.sweep.objects: {unknown} are not selected objects of this config")
    if sweep_objects:
        dts, drs = sorted(sw["dt_mm"]), sorted(sw["dr_deg"])
        settings = sorted({(dt, drs[0]) for dt in dts} | {(dts[0], dr) for dr in drs})
        for o in sweep_objects:
            for dt, dr in settings:
                add(f"sweep_dt{dt}_dr{dr}_{o}", [o], (s["sampler"], dt, dr), role="sweep")
    g17 = models_cfg.get("garon2017") or {}
    g17_setting = (g17.get("sampler"), g17.get("dt_mm"), g17.get("dr_deg"))
    g17_net = {"architecture": "garon2017", "width": g17.get("width")}
    if g17.get("enabled", True):
        for o in benchmark:
            name = f"garon2017_{o}"
            add(name, [o], g17_setting, g17_net, g17["lr"], role="garon2017")
            if pretrained and g17.get("pretrained"):
                plan[name].update(init=g17["pretrained"], lr=train_cfg["finetune_lr"])
                add_occluder(name, "finetune_occluder")
                add_hands(name, "finetune_hands")
    if g17.get("generic") and others:
        add("garon2017_generic", others, g17_setting, g17_net, g17["lr"], role="garon2017_generic")
    return plan


def model_dir(plan: dict, name: str) -> str:
    """Where model ``name`` of the plan lives: ``results/models/<name>``, or the folder it is used
    from when this run does not train it (``use``)."""
    return plan[name].get("use") or f"results/models/{name}"


def trained_models(plan: dict) -> list:
    """The models this run trains (all but those it uses as they are)."""
    return [m for m in plan if not plan[m].get("use")]


def datasets_of(plan: dict) -> list:
    """The pair stores the models this run trains need."""
    return sorted({d for m in plan.values() if not m.get("use") for d in m["datasets"]})


# ------------------------------------------------------------------------ the evaluation plan
TABLE3_LABELS = {
    "specific": "Ours specific", "multi": "Ours multi-object", "generic": "Ours generic (others only)",
    "loo": "Ours generic (leave-one-out)", "garon2017": "Garon and Lalonde 2017", "tan2015": "Tan et al. 2015",
    "icp": "ICP (point-to-plane)", "static": "Static (sanity)", "ground_truth": "Ground truth (sanity)",
}


def tracker_plan(eval_cfg: dict, model_plan: dict, benchmark: list) -> dict:
    """Every tracker of the evaluation: name -> ``{"kind", "table", "label", "models", "objects"}``.

    Deep trackers come from the model plan (:func:`model_plan`), one tracker per
    role, each object tracked by the model meant for it: ``specific`` (``specific_<o>``),
    ``multi``, ``generic`` (never saw a benchmark object), ``loo`` (``loo_<o>``, never saw o),
    ``garon2017`` (``garon2017_<o>``) and the Table 2 trackers ``sweep_dt<mm>_dr<deg>``.
    ``kind`` is ``deep``, ``tan2015``, ``icp``, ``static``, ``ground_truth``, ``custom`` (a
    user's class, ``evaluate.custom``) or ``external`` (a folder of release-format predictions,
    ``evaluate.external``); ``table`` is ``table3``, ``table2`` (with ``setting`` = [Dt mm, Dr
    deg]) or ``sanity``."""
    plan: dict = {}

    def entry(name, kind, table, objects, models=None, label=None, **extra):
        plan[name] = {"name": name, "kind": kind, "table": table, "label": label or TABLE3_LABELS.get(name, name),
                      "objects": list(objects), "models": dict(models or {}), **extra}

    by_role: dict = {}
    for model, m in model_plan.items():
        role = m["role"]
        if role in ("specific", "garon2017"):
            by_role.setdefault(role, {})[m["objects"][0]] = model
        elif role in ("multi", "generic"):
            by_role.setdefault(role, {}).update({o: model for o in benchmark})
        elif role == "loo":
            (left_out,) = [o for o in benchmark if o not in m["objects"]]
            by_role.setdefault("loo", {})[left_out] = model
        elif role == "sweep":
            suffix = "_" + m["objects"][0]  # object ids may hold underscores: strip the whole id
            name = model[: -len(suffix)] if model.endswith(suffix) else model
            by_role.setdefault(name, {})[m["objects"][0]] = model
    for role in ("specific", "multi", "generic", "loo", "garon2017"):
        if role in by_role:
            entry(role, "deep", "table3", [o for o in benchmark if o in by_role[role]], by_role[role])
    if eval_cfg["tan2015"]["enabled"]:
        entry("tan2015", "tan2015", "table3", benchmark, {o: f"tan2015_{o}" for o in benchmark})
    if eval_cfg["icp"]["enabled"]:
        entry("icp", "icp", "table3", benchmark)
    for name, models in sorted(by_role.items()):
        if name.startswith("sweep_"):
            d = parse_dataset_name(model_plan[next(iter(models.values()))]["datasets"][0])
            entry(name, "deep", "table2", sorted(models), models, label=name, setting=[d["dt_mm"], d["dr_deg"]])
    for name, spec in eval_cfg["custom"].items():
        entry(name, "custom", "table3", benchmark, label=spec.get("label", name), cls=spec["class"],
              kwargs=dict(spec.get("kwargs", {})))
    for name, folder in eval_cfg["external"].items():
        entry(name, "external", "table3", benchmark, folder=str(folder))
    if eval_cfg["sanity"]:
        entry("static", "static", "sanity", benchmark)
        entry("ground_truth", "ground_truth", "sanity", benchmark)
    clash = sorted(set(eval_cfg["custom"]) & set(eval_cfg["external"]))
    if clash:
        raise ValueError(f"evaluate: {clash} named both as a custom and as an external tracker")
    return plan


def forest_dir(model: str) -> str:
    """Where the Tan et al. 2015 forest ``tan2015_<object>`` of :func:`tracker_plan` is saved
    (rule ``train_forest``)."""
    return f"results/forests/{model}"


def forest_settings(eval_cfg: dict) -> dict:
    """The ``evaluate.tan2015`` settings a forest's training depends on (the rest, ``enabled``
    and ``iterations``, are the tracker's; ``sampler``, ``dt_mm`` and ``dr_deg`` choose its pair
    store, :func:`forest_dataset`)."""
    return {k: v for k, v in eval_cfg["tan2015"].items() if k not in ("enabled", "iterations")}


def forest_dataset(object_id: str, eval_cfg: dict) -> str:
    """The pair store a Tan et al. 2015 forest of ``object_id`` is fitted on
    (:func:`dataset_name` of the ``evaluate.tan2015`` sampler, Dt and Dr); with the defaults it
    is the Garon and Lalonde 2017 models' store (uniform, 20 mm, 10 deg)."""
    c = eval_cfg["tan2015"]
    return dataset_name(object_id, c["sampler"], c["dt_mm"], c["dr_deg"])


def depth_check_settings(eval_cfg: dict, table2: bool) -> dict:
    """The depth check (``evaluate.depth_check``) a deep tracker runs, and its closed loop:
    ``{"enabled", "truncation_mm"}``, off for a Table 2 tracker (``table2``) unless
    ``depth_check.table2``: Table 2 studies the network's training parameters (Dt, Dr), which a
    check that refuses most of the network's steps would hide (docs/tracking.md, "The depth
    check")."""
    dc = eval_cfg["depth_check"]
    return {"enabled": bool(dc["enabled"] and (dc["table2"] or not table2)), "truncation_mm": dc["truncation_mm"]}


def tracker_settings(entry: dict, eval_cfg: dict) -> dict:
    """The part of the ``evaluate`` config one tracker's jobs depend on (their Snakemake params:
    adding a tracker or changing another's settings must not rerun this one): the protocol
    settings, plus the iterations, device, pose samples and depth check of a deep tracker or the section of its
    kind."""
    out = {"reset_every": eval_cfg["reset_every"], "failure": dict(eval_cfg["failure"])}
    if entry["kind"] == "deep":
        out.update(iterations=eval_cfg["iterations"], device=eval_cfg["device"], pose_samples=dict(eval_cfg["pose_samples"]),
                   depth_check=depth_check_settings(eval_cfg, entry["table"] == "table2"))
    elif entry["kind"] == "icp":
        out["icp"] = dict(eval_cfg["icp"])
    elif entry["kind"] == "tan2015":  # the forest's own settings are its model's (rule train_forest)
        out["tan2015"] = {"iterations": eval_cfg["tan2015"]["iterations"]}
    return out
