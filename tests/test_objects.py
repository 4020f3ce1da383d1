import json
import shutil

import numpy as np
import pandas as pd
import pytest

from sixdof.objects import ObjectsSheetError, prepare_object, read_objects_sheet, select_objects


def test_bundled_sheet(data_dir):
    sheet = read_objects_sheet(data_dir / "objects.tsv")
    bench = sheet.index[sheet.role == "benchmark"].tolist()
    assert sorted(bench) == sorted(["clock", "cookiejar", "dog", "dragon", "kinect", "lego", "shoe",
                                    "skull", "turtle", "walkman", "wateringcan"])
    assert (sheet.role == "other").sum() >= 30  # the paper's generic model uses 30 others
    assert (sheet.licence != "").all() and (sheet.source != "").all()


def test_data_folder_budget(data_dir):
    total = sum(f.stat().st_size for f in data_dir.rglob("*") if f.is_file())
    assert total < 40 * 2**20


def write_sheet(tmp_path, data_dir, rows):
    (tmp_path / "objects").mkdir(exist_ok=True)
    shutil.copytree(data_dir / "objects/lego", tmp_path / "objects/lego", dirs_exist_ok=True)
    df = pd.DataFrame(rows, columns=["id", "mesh", "role", "symmetry", "source", "licence"])
    path = tmp_path / "objects.tsv"
    df.to_csv(path, sep="\t", index=False)
    return path


@pytest.mark.parametrize("row, message", [
    (["../etc", "objects/lego/model.ply", "benchmark", "none", "s", "l"], "id must match"),
    (["lego; rm -rf /", "objects/lego/model.ply", "benchmark", "none", "s", "l"], "id must match"),
    (["Lego", "objects/lego/model.ply", "benchmark", "none", "s", "l"], "id must match"),
    (["lego", "objects/nope/model.ply", "benchmark", "none", "s", "l"], "not found"),
    (["lego", "../objects/lego/model.ply", "benchmark", "none", "s", "l"], "inside"),
    (["lego", "objects/lego/model.ply", "tracked", "none", "s", "l"], "role must be"),
    (["lego", "objects/lego/model.ply", "benchmark", "radial", "s", "l"], "symmetry must be"),
])
def test_bad_rows(tmp_path, data_dir, row, message):
    path = write_sheet(tmp_path, data_dir, [row])
    with pytest.raises(ObjectsSheetError, match=message) as err:
        read_objects_sheet(path)
    assert str(path) in str(err.value)


def test_duplicate_ids_and_selection(tmp_path, data_dir):
    row = ["lego", "objects/lego/model.ply", "benchmark", "none", "s", "l"]
    with pytest.raises(ObjectsSheetError, match="duplicate"):
        read_objects_sheet(write_sheet(tmp_path, data_dir, [row, row]))
    sheet = read_objects_sheet(write_sheet(tmp_path, data_dir, [row]))
    assert select_objects(sheet, "benchmark", "all") == ["lego"]
    with pytest.raises(ObjectsSheetError, match="does not list"):
        select_objects(sheet, "benchmark", ["dragon"])


def test_prepare_object(tmp_path, data_dir):
    out = tmp_path / "o"
    info = prepare_object(data_dir / "objects/lego/model.ply", out / "info.json", out / "pts.npz",
                          out / "preview.png", "lego", n_points=500, seed=3, preview_px=64)
    assert json.loads((out / "info.json").read_text())["diameter_m"] == info["diameter_m"]
    assert 0.30 < info["diameter_m"] < 0.31  # the duplo toy is 30.4 cm long
    pts = np.load(out / "pts.npz")
    lo = np.array(info["min_m"])
    assert pts["points_m"].shape == (500, 3)
    assert (pts["points_m"] >= lo - 1e-6).all() and (pts["points_m"] <= lo + info["size_m"] + 1e-6).all()
    assert (out / "preview.png").stat().st_size > 1000
