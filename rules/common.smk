# Config validation, the objects sheet and input functions shared by every stage.

from snakemake.utils import validate

from sixdof.formats import SCHEMA_DIR
from sixdof.objects import read_objects_sheet, select_objects
from sixdof.hashing import config_hash, derive_seed
from sixdof.plan import (DATASET_PATTERN, HAND_BANK, MODEL_PATTERN, calibration_sessions, closed_loop_dataset, dataset_name, dataset_spec, datasets_of,
                         depth_check_settings, forest_dataset, forest_dir, forest_settings, model_dir, model_plan, parse_dataset_name, release_sequences,
                         object_session_suffixes, session_names, tracker_plan, tracker_settings,
                         trained_models)


validate(config, str(SCHEMA_DIR / "config.schema.yaml"))

# provenance of the packaged sequences: only the sections they depend on (a new tracker or model
# setting must not repackage the data)
CAPTURE_HASH = config_hash({k: config[k] for k in ("seed", "capture", "simulate", "calibration", "package")})
OBJECTS = read_objects_sheet(config["objects_sheet"])
validate(OBJECTS, str(SCHEMA_DIR / "objects.schema.yaml"))

BENCHMARK_OBJECTS = select_objects(OBJECTS, "benchmark", config["objects"]["benchmark"])
OTHER_OBJECTS = select_objects(OBJECTS, "other", config["objects"]["other"])
ALL_OBJECTS = BENCHMARK_OBJECTS + OTHER_OBJECTS
# the simulated lab's clutter: sheet ids, never a tracked object
CLUTTER_OBJECTS = list(config["simulate"]["clutter"])
_bad = sorted(set(CLUTTER_OBJECTS) - set(OBJECTS.index)) + sorted(set(CLUTTER_OBJECTS) & set(BENCHMARK_OBJECTS))
if _bad:
    raise ValueError(f"config simulate.clutter: {_bad} are not in {config['objects_sheet']} or are benchmark objects")


wildcard_constraints:
    object=r"[a-z][a-z0-9_]{0,63}",
    session=r"calib_[a-z0-9_]+|[a-z][a-z0-9_]{0,63}-[a-z0-9_]+",


def object_mesh(wildcards):
    """Mesh file of one object, from the objects sheet."""
    return OBJECTS.loc[wildcards.object, "mesh_path"]


def object_seed(name):
    """A stable per-name seed derived from the master seed (independent of job order)."""
    return derive_seed(config["seed"], name)


# ------------------------------------------------------------------------ capture sessions
from pathlib import Path

from sixdof.scenarios import SEQUENCE_PATTERN, sequence_names

SEQUENCES = sequence_names(config["capture"]["scenarios"])
SESSIONS = session_names(BENCHMARK_OBJECTS, SEQUENCES, config["capture"]["pivot_corners"])
CALIB_SESSIONS = calibration_sessions(config["capture"]["pivot_corners"])
OBJECT_SESSION_SUFFIXES = object_session_suffixes(SEQUENCES)
SIMULATED = config["capture"]["source"] == "simulated"
# raw logs: written by the simulator, or a folder of real recordings with the same layout
RAW_DIR = "resources/raw" if SIMULATED else config["capture"]["source"]


def session_objects(wildcards):
    """Mesh files a session needs (its object, if any)."""
    obj = wildcards.session.partition("-")[0]
    return [OBJECTS.loc[obj, "mesh_path"]] if obj in OBJECTS.index else []


wildcard_constraints:
    sequence=SEQUENCE_PATTERN,


def object_sessions_raw(wildcards):
    """The raw folders of one object's sessions: its object calibration, then its sequences."""
    return [f"{RAW_DIR}/{wildcards.object}-{s}" for s in OBJECT_SESSION_SUFFIXES]


def object_sequences_raw(wildcards):
    """The raw folders of one object's sequences."""
    return [f"{RAW_DIR}/{wildcards.object}-{s}" for s in SEQUENCES]


def object_calibration_inputs(wildcards):
    """Inputs of one object's calibration; the manual adjustment file only when it exists."""
    obj = wildcards.object
    inputs = {
        "raw": f"{RAW_DIR}/{obj}-objcal",
        "checked": f"results/ingest/{obj}-objcal.json",
        "mesh": OBJECTS.loc[obj, "mesh_path"],
        "kinect": "results/calibration/kinect.json",
        "sync": "results/calibration/sync.json",
        "depth": "results/calibration/depth_correction.json",
    }
    manual = Path(config["calibration"]["manual_adjustments_dir"]) / f"{obj}.yaml"
    if manual.is_file():
        inputs["manual"] = str(manual)
    return inputs


# sequences of a downloaded release of the authors' dataset, to import (exchange.release_dir)
RELEASE_SEQUENCES = (release_sequences(config["exchange"]["release_dir"], SEQUENCE_PATTERN)
                     if config["exchange"]["release_dir"] else [])


# ------------------------------------------------------------------ training pairs and models

MODEL_PLAN = model_plan(config["models"], config["synth"], config["train"], BENCHMARK_OBJECTS, OTHER_OBJECTS)
# the train section as one training job depends on it: where a model starts and its learning rate
# are in its plan entry, so switching train.init retrains only the models it concerns
TRAIN_SETTINGS = {k: v for k, v in config["train"].items() if k not in ("init", "pretrained", "finetune_lr", "finetune_occluder")}
DATASETS = datasets_of(MODEL_PLAN)
# the pretrained models this config trains (the pretrain target; config/pretrain.yaml, config/pretrain_garon2017.yaml)
PRETRAINED_MODELS = [m for m in ("generic", "garon2017_generic") if m in MODEL_PLAN and not MODEL_PLAN[m].get("use")]
# the Tan et al. 2015 forests' pair stores (with the defaults, the Garon and Lalonde 2017 models')
FOREST_DATASETS = [forest_dataset(o, config["evaluate"]) for o in BENCHMARK_OBJECTS] if config["evaluate"]["tan2015"]["enabled"] else []
# the pair store of each benchmark object at the default setting, compared with its captures
GAP_DATASETS = [dataset_name(o, config["synth"]["sampler"], config["synth"]["dt_mm"], config["synth"]["dr_deg"])
                for o in BENCHMARK_OBJECTS]


wildcard_constraints:
    dataset=DATASET_PATTERN,
    model=MODEL_PATTERN,
    pretrained="generic|garon2017_generic",


def synth_background_source(wildcards):
    """The empty-scene recording of the capture source, or a folder of RGB-D frames."""
    src = config["synth"]["backgrounds"]
    return f"{RAW_DIR}/calib_background" if src == "simulated" else src


def dataset_mesh(wildcards):
    return OBJECTS.loc[parse_dataset_name(wildcards.dataset)["object"], "mesh_path"]


def dataset_info(wildcards):
    return f"results/objects/{parse_dataset_name(wildcards.dataset)['object']}/model_info.json"


def pair_spec(wildcards):
    """The PairSpec fields of one dataset (sixdof.training.dataset_spec)."""
    return dataset_spec(wildcards.dataset, config["synth"])


def forest_pairs(wildcards):
    """The pair store the Tan et al. 2015 forest of one object is fitted on (sixdof.plan.forest_dataset)."""
    return f"results/synth/{forest_dataset(wildcards.object, config['evaluate'])}.zarr"


def model_stores(wildcards):
    if wildcards.model not in MODEL_PLAN or MODEL_PLAN[wildcards.model].get("use"):
        raise ValueError(f"model {wildcards.model!r} is not trained by this run; it trains {trained_models(MODEL_PLAN)}")
    return [f"results/synth/{d}.zarr" for d in MODEL_PLAN[wildcards.model]["datasets"]]


def model_hands(wildcards):
    """The hand-sprite bank of a model trained with holding hands (train.finetune_hands, train.hands), else nothing."""
    hands = MODEL_PLAN[wildcards.model].get("hands")
    return [hands["bank"]] if hands else []


def model_init(wildcards):
    """The model a fine-tuned model starts from (train.init: pretrained), else nothing."""
    init = MODEL_PLAN[wildcards.model].get("init")
    return [init] if init else []


# ------------------------------------------------------------------------------ evaluation
TRACKERS = tracker_plan(config["evaluate"], MODEL_PLAN, BENCHMARK_OBJECTS)
RUN_TRACKERS = [t for t, e in TRACKERS.items() if e["kind"] != "external"]
EXTERNAL_TRACKERS = [t for t, e in TRACKERS.items() if e["kind"] == "external"]
TABLE3_TRACKERS = [t for t, e in TRACKERS.items() if e["table"] in ("table3", "sanity")]
TABLE2_TRACKERS = [t for t, e in TRACKERS.items() if e["table"] == "table2"]


def _one_of(names):
    """A wildcard regex matching exactly these names (and nothing when there are none)."""
    return "|".join(names) if names else "(?!x)x"


wildcard_constraints:
    tracker=r"[a-z][a-z0-9_]{0,63}",


def tracker_model(wildcards):
    """The model directory a tracker uses for this object: a deep model, or the Tan et al. forest
    (rule train_forest); none for the other trackers."""
    entry = TRACKERS[wildcards.tracker]
    if wildcards.object not in entry["objects"]:
        raise ValueError(f"tracker {wildcards.tracker!r} does not track {wildcards.object!r}")
    if entry["kind"] == "deep":
        return [model_dir(MODEL_PLAN, entry["models"][wildcards.object])]
    if entry["kind"] == "tan2015":
        return [forest_dir(entry["models"][wildcards.object])]
    return []


def tracker_iterations(wildcards):
    """The closed-loop file that fixes a deep tracker's iterations for this object
    (evaluate.iterations: auto, rule closed_loop); none otherwise."""
    entry = TRACKERS[wildcards.tracker]
    if entry["kind"] != "deep" or config["evaluate"]["iterations"] != "auto":
        return []
    return [f"results/closed_loop/{entry['models'][wildcards.object]}/{wildcards.object}.json"]


# every closed-loop file of the run, one per deep tracker's model and object (made by rule closed_loop)
CLOSED_LOOPS = sorted({f"results/closed_loop/{e['models'][o]}/{o}.json" for e in TRACKERS.values()
                       if e["kind"] == "deep" and config["evaluate"]["iterations"] == "auto" for o in e["objects"]})


def looped_store(wildcards):
    """The pair store of the object with the model's sampler, Dt and Dr (rule closed_loop;
    sixdof.plan.closed_loop_dataset)."""
    return f"results/synth/{closed_loop_dataset(MODEL_PLAN[wildcards.model], wildcards.object)}.zarr"


def looped_depth_check(wildcards):
    """The depth check of a model's closed loop: its tracker's (a Table 2 model's is off unless
    evaluate.depth_check.table2)."""
    return depth_check_settings(config["evaluate"], MODEL_PLAN[wildcards.model]["role"] == "sweep")


def looped_model(wildcards):
    if wildcards.model not in MODEL_PLAN:
        raise ValueError(f"model {wildcards.model!r} is not in this run's plan {sorted(MODEL_PLAN)}")
    return model_dir(MODEL_PLAN, wildcards.model)


def object_sequence_sheet(wildcards):
    """The sheet of one object's packaged sequence stores (rule package_object writes it after
    them): a tracking job's one input for its 27 stores, which it reads from the sheet
    (sixdof.packaging.sheet_stores). Snakemake then checks 1 file per job, not 27: at the paper's
    scale 5,346 fewer input files of the DAG."""
    return f"results/sequences/{wildcards.object}/sequences.csv"


def external_csvs(wildcards):
    folder = TRACKERS[wildcards.tracker]["folder"]
    return expand("{folder}/{object}_{sequence}/prediction_pose.csv", folder=folder, object=wildcards.object,
                  sequence=SEQUENCES)


def tracker_scores(trackers):
    """The per-frame score files of these trackers, one per tracked object (rules track and
    import_predictions score the sequences they write predictions for)."""
    return [f"results/scores/{t}/{o}.parquet" for t in trackers for o in TRACKERS[t]["objects"]]


def tracker_predictions(wildcards):
    """Every prediction file of one tracker, and the stores holding their ground truth."""
    objects = TRACKERS[wildcards.tracker]["objects"]
    return {
        "predictions": expand("results/predictions/{tracker}/{object}/{sequence}.parquet", tracker=wildcards.tracker,
                              object=objects, sequence=SEQUENCES),
        "stores": expand("results/sequences/{object}/{sequence}.zarr", object=objects, sequence=SEQUENCES),
    }
