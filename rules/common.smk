# Config validation, the objects sheet and input functions shared by every stage.
import hashlib
import json

from snakemake.utils import validate

from sixdof.objects import read_objects_sheet, select_objects


validate(config, "../schemas/config.schema.yaml")

OBJECTS = read_objects_sheet(config["objects_sheet"])
validate(OBJECTS, "../schemas/objects.schema.yaml")

BENCHMARK_OBJECTS = select_objects(OBJECTS, "benchmark", config["objects"]["benchmark"])
OTHER_OBJECTS = select_objects(OBJECTS, "other", config["objects"]["other"])
ALL_OBJECTS = BENCHMARK_OBJECTS + OTHER_OBJECTS


wildcard_constraints:
    object=r"[a-z][a-z0-9_]{0,63}",


def object_mesh(wildcards):
    """Mesh file of one object, from the objects sheet."""
    return OBJECTS.loc[wildcards.object, "mesh_path"]


def object_seed(name):
    """A stable per-name seed derived from the master seed (independent of job order)."""
    digest = hashlib.sha256(f"{config['seed']}:{name}".encode()).hexdigest()
    return int(digest[:8], 16)
