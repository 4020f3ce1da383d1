"""Pairs against captures: the statistics on constructed observations with known answers, and on
a real pair store (its object mask is the render's)."""
import numpy as np
import pytest

from sixdof.domain_gap import observation_stats, pair_stats, surface_steps
from sixdof.synth import FAR_M, PairSpec, synthesize


def test_known_answers():
    rgb = np.zeros((2, 4, 4, 3), np.uint8)
    rgb[0, :2] = (10, 20, 30)            # image 0: the object is the top half
    rgb[1, :, :2] = (30, 40, 50)         # image 1: the left half
    masks = np.zeros((2, 4, 4), bool)
    masks[0, :2], masks[1, :, :2] = True, True
    rel = np.full((2, 4, 4), FAR_M, np.float32)
    rel[0, :2] = 0.01
    rel[0, 0, 0] = FAR_M                 # one hole on the object
    rel[1, :, :2] = -0.02
    rel[1, :, 2] = 0.05                  # background near the object's depth (half-width 0.1 m)
    s = observation_stats(rgb, rel, masks, 0.1, FAR_M)
    assert s["object_pixels"] == 16 and s["images"] == 2
    assert s["mean_r"] == pytest.approx(20.0) and s["std_r"] == pytest.approx(10.0)
    assert s["hole_rate"] == pytest.approx(1 / 16) and s["near_background"] == pytest.approx(4 / 16)
    assert np.isnan(s["covered"])                                     # no clean depth given
    # the object alone would read 0.01 / -0.02 (as observed); a hand covers 3 pixels of image 1
    # 40 mm in front and one 300 mm in front, one more only 10 mm in front (not counted), and the
    # hole is not covered
    clean = np.where(masks, rel, FAR_M)
    clean[0, 0, 0] = 0.01
    covered = rel.copy()
    covered[1, 0:3, 0] -= 0.04
    covered[1, 0, 1] -= 0.3
    covered[1, 3, 0] -= 0.01
    s = observation_stats(rgb, covered, masks, 0.1, FAR_M, clean)
    # every object pixel of these 4 x 4 images touches the silhouette: none is counted
    assert np.isnan(s["covered"]) and s["hole_rate"] == pytest.approx(1 / 16)
    # inside a larger object (8 x 8, a 2 cm step down its middle) the same cover counts; the
    # pixels along the step and the silhouette are left out of both counts
    obj = np.zeros((10, 10), bool)
    obj[1:9, 1:9] = True
    surface = np.where(obj, 0.0, FAR_M)
    surface[:, 5:9] = np.where(obj[:, 5:9], 0.02, FAR_M)
    assert surface_steps(surface, obj, 0.015).sum() == 28 + 12                    # the rim, and both sides of the step
    seen = surface.copy()
    seen[2:4, 2:4] -= 0.04                                                       # a fingertip 40 mm in front
    seen[6, 6] -= 0.3                                                            # something 300 mm in front
    s = observation_stats(np.zeros((1, 10, 10, 3), np.uint8), seen[None], obj[None], 0.1, FAR_M, surface[None])
    assert s["covered"] == pytest.approx(5 / 24) and s["covered_near"] == pytest.approx(4 / 24)


def test_pair_store_statistics_use_its_object_mask(tmp_path, data_dir):
    aug = {**PairSpec().augment, "hand": 0.0, "background": 0.0, "kinect_depth": 0.0, "depth_noise_mm": 0.0}
    for name, holes in (("none", 0.0), ("kinect", 1.0)):
        synthesize(tmp_path / f"{name}.zarr", "lego", data_dir / "objects/lego/model.ply", 0.12, 32,
                   PairSpec(crop_px=24, augment={**aug, "holes": holes}), seed=1, chunk_pairs=16, shard_chunks=1)
    mesh = data_dir / "objects/lego/model.ply"
    s = pair_stats(tmp_path / "none.zarr", mesh_path=mesh)
    # without the hole model, rendered object pixels all have depth, and nothing but the object is near its depth
    assert s["images"] == 32 and s["hole_rate"] == 0.0 and s["near_background"] == 0.0
    assert 0 < s["mean_r"] < 255
    # the object rendered again at pose B is the observation itself: nothing covers it (up to the odd
    # pixel where this process's renderer, with or without MSAA, rasterises differently)
    assert s["covered"] < 0.002 and s["covered_near"] <= s["covered"] and np.isnan(pair_stats(tmp_path / "none.zarr")["covered"])
    synthesize(tmp_path / "hands.zarr", "lego", mesh, 0.12, 32, PairSpec(crop_px=24, augment={**aug, "hand": 1.0}),
               seed=1, chunk_pairs=16, shard_chunks=1)
    assert pair_stats(tmp_path / "hands.zarr", mesh_path=mesh)["covered"] > 0.05
    # with it, about the captures' share of the object loses its depth (synth.KINECT_HOLES)
    assert 0.1 < pair_stats(tmp_path / "kinect.zarr")["hole_rate"] < 0.35
