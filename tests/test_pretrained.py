"""The committed pretrained generic model: its provenance matches the config that makes it."""
import copy
import json
import subprocess

import pytest
import yaml
from snakemake.utils import validate

from conftest import ROOT
from sixdof.hashing import config_hash
from sixdof.training import OUTPUTS, PROVENANCE, load_model, planned_training_config


def merged_config(*files):
    """config.yaml with the given config files on top, as ``snakemake --configfile`` merges them
    (nested sections updated key by key), then validated with the schema's defaults."""
    def update(base, over):
        for k, v in over.items():
            if isinstance(v, dict) and isinstance(base.get(k), dict):
                update(base[k], v)
            else:
                base[k] = copy.deepcopy(v)
    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    for f in files:
        update(cfg, yaml.safe_load((ROOT / f).read_text()))
    validate(cfg, str(ROOT / "src/sixdof/schemas/config.schema.yaml"))
    return cfg


def test_the_default_run_starts_from_the_committed_pretrained_model():
    cfg = merged_config()
    assert cfg["train"]["init"] == "pretrained"
    net, meta = load_model(ROOT / cfg["train"]["pretrained"])
    # the fine-tuned models share its network, input size and pose-change scales
    assert meta["network"] == {"architecture": cfg["train"]["architecture"], "width": cfg["train"]["width"],
                               "input_px": cfg["synth"]["crop_px"]}
    assert meta["dt_m"] == cfg["synth"]["dt_mm"] / 1000 and meta["dr_deg"] == cfg["synth"]["dr_deg"]
    assert not set(meta["objects"]) & set(cfg["objects"]["benchmark"])   # it has seen no benchmark object
    size = sum(f.stat().st_size for f in (ROOT / cfg["train"]["pretrained"]).iterdir())
    assert size <= 20 * 2 ** 20


def test_pretrained_provenance_matches_the_config_that_makes_it():
    folder = ROOT / merged_config()["train"]["pretrained"]
    prov = json.loads((folder / PROVENANCE).read_text())
    meta = json.loads((folder / "model.json").read_text())
    cfg = merged_config("config/pretrain.yaml")
    expected = planned_training_config(cfg, "generic")
    assert meta["training"]["config_hash"] == prov["config_hash"] == config_hash(expected), \
        "config/pretrain.yaml (or config.yaml's synth/train sections) changed since the weights were made: remake them (README)"
    tr = meta["training"]
    assert prov["samples_seen"] == tr["samples_seen"] == sum(h["pairs"] for h in tr["history"])
    assert prov["val_correlation"] == tr["val_correlation"] and sorted(prov["val_correlation"]) == sorted(OUTPUTS)
    assert prov["best_val_loss"] == tr["best_val_loss"] == min(h["val_loss"] for h in tr["history"])
    # made from this very config/pretrain.yaml (the export names it by an absolute or a relative path)
    import hashlib

    (made_from,) = [h for f, h in prov["config_files"].items() if f.endswith("config/pretrain.yaml")]
    assert made_from == hashlib.sha256((ROOT / "config/pretrain.yaml").read_bytes()).hexdigest()
    assert not prov["dirty"]
    # the commit that made it is in this repository's history
    res = subprocess.run(["git", "-C", str(ROOT), "merge-base", "--is-ancestor", prov["commit"], "HEAD"])
    if res.returncode not in (0, 1):
        pytest.skip("no git history here (a shallow or exported copy)")
    assert res.returncode == 0, f"the commit {prov['commit']} that made the weights is not an ancestor of HEAD"
