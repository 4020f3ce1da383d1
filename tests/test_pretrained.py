"""The committed pretrained models (the generic model of Ours, the 2017 baseline's start): their
provenance matches the config that makes them."""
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


# the committed pretrained models: (where config.yaml names it, the config that makes it, the model it is
# of that config's plan, and the network, sampler and scales its fine-tuned models share)
PRETRAINED = {
    "generic": (("train", "pretrained"), "config/pretrain.yaml", "generic",
                lambda c: ({"architecture": c["train"]["architecture"], "width": c["train"]["width"]},
                           c["synth"]["dt_mm"], c["synth"]["dr_deg"])),
    "garon2017": (("models", "garon2017", "pretrained"), "config/pretrain_garon2017.yaml", "garon2017_generic",
                  lambda c: ({"architecture": "garon2017", "width": c["models"]["garon2017"]["width"]},
                             c["models"]["garon2017"]["dt_mm"], c["models"]["garon2017"]["dr_deg"])),
}


def pretrained_folder(cfg, which):
    section = cfg
    for key in PRETRAINED[which][0]:
        section = section[key]
    return ROOT / section


@pytest.mark.parametrize("which", sorted(PRETRAINED))
def test_the_default_run_starts_from_the_committed_pretrained_model(which):
    cfg = merged_config()
    assert cfg["train"]["init"] == "pretrained"
    net, meta = load_model(pretrained_folder(cfg, which))
    # the fine-tuned models share its network, input size and pose-change scales
    network, dt_mm, dr_deg = PRETRAINED[which][3](cfg)
    assert meta["network"] == {**network, "input_px": cfg["synth"]["crop_px"]}
    assert meta["dt_m"] == dt_mm / 1000 and meta["dr_deg"] == dr_deg
    assert not set(meta["objects"]) & set(cfg["objects"]["benchmark"])   # it has seen no benchmark object
    size = sum(f.stat().st_size for f in pretrained_folder(cfg, which).iterdir())
    assert size <= 20 * 2 ** 20


@pytest.mark.parametrize("which", sorted(PRETRAINED))
def test_pretrained_provenance_matches_the_config_that_makes_it(which):
    _, config_file, model, _ = PRETRAINED[which]
    folder = pretrained_folder(merged_config(), which)
    prov = json.loads((folder / PROVENANCE).read_text())
    meta = json.loads((folder / "model.json").read_text())
    cfg = merged_config(config_file)
    expected = planned_training_config(cfg, model)
    assert meta["training"]["config_hash"] == prov["config_hash"] == config_hash(expected), \
        f"{config_file} (or config.yaml's synth/train sections) changed since the weights were made: remake them (README)"
    tr = meta["training"]
    assert prov["samples_seen"] == tr["samples_seen"] == sum(h["pairs"] for h in tr["history"])
    assert prov["val_correlation"] == tr["val_correlation"] and sorted(prov["val_correlation"]) == sorted(OUTPUTS)
    assert prov["best_val_loss"] == tr["best_val_loss"] == min(h["val_loss"] for h in tr["history"])
    # made from this very config/pretrain.yaml (the export names it by an absolute or a relative path)
    import hashlib

    (made_from,) = [h for f, h in prov["config_files"].items() if f.endswith(config_file)]
    assert made_from == hashlib.sha256((ROOT / config_file).read_bytes()).hexdigest()
    assert not prov["dirty"]
    # the commit that made it is in this repository's history
    res = subprocess.run(["git", "-C", str(ROOT), "merge-base", "--is-ancestor", prov["commit"], "HEAD"])
    if res.returncode not in (0, 1):
        pytest.skip("no git history here (a shallow or exported copy)")
    assert res.returncode == 0, f"the commit {prov['commit']} that made the weights is not an ancestor of HEAD"
