"""Round trips through the authors' release layout and the BOP format."""
import json

import numpy as np
import pytest

from conftest import small_sequence
from sixdof.camera import Intrinsics
from sixdof.exchange import ExchangeFormatError, export_bop, export_release, import_release, read_bop_scene, read_pose_csv
from sixdof.sequences import open_sequence

INTR = Intrinsics(300.0, 300.0, 79.5, 59.5, 160, 120)


@pytest.fixture
def store(tmp_path, rng):
    return small_sequence(tmp_path / "lego" / "occlusion_h_30.zarr", rng)


def test_release_round_trip(store, tmp_path, data_dir):
    out = export_release(store, tmp_path / "release", data_dir / "objects/lego/model.ply")
    assert out.name == "lego_occlusion_h_30" and (tmp_path / "release/lego/geometry.ply").is_file()
    gl = np.load(out / "poses.npy").reshape(-1, 4, 4)
    a = open_sequence(store)
    assert gl[0, 2, 3] < 0  # OpenGL: the object in front has z < 0
    assert np.allclose(read_pose_csv(out / "ground_truth_pose.csv"), gl)
    back = open_sequence(import_release(out, tmp_path / "back.zarr"))
    assert np.array_equal(back.rgb(slice(None)), a.rgb(slice(None)))
    assert np.array_equal(back.depth_mm(slice(None)), a.depth_mm(slice(None)))
    assert np.allclose(back.poses[a.valid], a.poses[a.valid], atol=1e-12)
    assert np.array_equal(back.valid, a.valid) and back.intrinsics == a.intrinsics
    assert back.attrs["scenario"] == "occlusion" and back.name == "occlusion_h_30"


def test_bop_round_trip(store, tmp_path, data_dir):
    root = export_bop([store], {"lego": data_dir / "objects/lego/model.ply"}, tmp_path / "bop")
    rgb, depth, poses, K = read_bop_scene(root / "000001")
    a = open_sequence(store)
    assert np.array_equal(rgb, a.rgb(slice(None))) and np.array_equal(depth, a.depth_mm(slice(None)))
    assert np.allclose(poses[a.valid], a.poses[a.valid], atol=1e-9) and np.isnan(poses[2]).all()
    assert np.allclose(K, INTR.K)
    info = json.loads((root / "models/models_info.json").read_text())
    assert 300 < info["1"]["diameter"] < 310  # millimetres
    gt_info = json.loads((root / "000001/scene_gt_info.json").read_text())
    assert gt_info["0"][0]["px_count_all"] > 0 and (root / "000001/mask_visib/000000_000000.png").is_file()


def test_bad_release_folders(tmp_path):
    with pytest.raises(ExchangeFormatError, match="no such sequence folder"):
        import_release(tmp_path / "nope", tmp_path / "x.zarr")
    d = tmp_path / "lego_stability_near_1"
    d.mkdir()
    (d / "camera.json").write_text(json.dumps({"focalX": 300, "focalY": 300, "centerX": 80, "centerY": 60, "width": 160, "height": 120}))
    np.save(d / "poses.npy", np.zeros((3, 12)))
    with pytest.raises(ExchangeFormatError, match=r"poses.npy: expected shape \(N, 16\)"):
        import_release(d, tmp_path / "x.zarr")
    assert not (tmp_path / "x.zarr").exists()
