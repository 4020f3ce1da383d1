import os
import shutil

import numpy as np
import pytest
import zarr

from sixdof import geometry as g
from sixdof.camera import Intrinsics
from sixdof.sequences import SequenceFormatError, SequenceWriter, open_sequence, write_sequence

INTR = Intrinsics(60.0, 60.0, 23.5, 15.5, 48, 32)


def make_frames(rng, n=10):
    rgb = rng.integers(0, 256, size=(n, 32, 48, 3), dtype=np.uint8)
    depth = rng.integers(0, 4000, size=(n, 32, 48), dtype=np.uint16)
    poses = np.stack([g.pose_from_rotvec(rng.normal(size=3) * 0.3, [0, 0, 1.0 + 0.01 * i]) for i in range(n)])
    valid = np.ones(n, bool)
    valid[3] = False
    times = np.arange(n) / 30.0 + 12.5
    return rgb, depth, poses, valid, times


def test_round_trip(tmp_path, rng):
    rgb, depth, poses, valid, times = make_frames(rng)
    mask = rng.random((10, 32, 48)) < 0.1
    p = write_sequence(tmp_path / "s.zarr", rgb, depth, poses, valid, times, INTR,
                       attrs={"object": "lego", "sequence": "stability_near_1", "scenario": "stability",
                              "params": {"distance_m": 0.8}, "fps": 30.0},
                       extra={"depth_corrected_mask": mask}, frames_per_shard=4)
    seq = open_sequence(p)
    assert len(seq) == 10 and seq.object == "lego" and seq.name == "stability_near_1"
    assert seq.intrinsics == INTR
    assert np.array_equal(seq.rgb(slice(None)), rgb)
    assert np.array_equal(seq.depth_mm(7), depth[7])
    assert np.allclose(seq.depth_m(7), depth[7] / 1000.0)
    assert np.array_equal(seq.poses, poses) and np.array_equal(seq.valid, valid)
    assert np.array_equal(seq.timestamps, times)
    assert np.array_equal(seq.extra("depth_corrected_mask", 2), mask[2])
    frames = list(seq)
    assert frames[3]["valid"] is False and frames[0]["rgb"].shape == (32, 48, 3)
    # one frame per chunk, 4 frames per shard file: ceil(10 / 4) = 3 files
    assert len(os.listdir(p / "rgb" / "c")) == 3
    assert zarr.open_group(str(p), mode="r")["rgb"].chunks == (1, 32, 48, 3)


def test_failed_write_leaves_nothing(tmp_path, rng):
    rgb, depth, poses, valid, times = make_frames(rng)
    target = tmp_path / "s.zarr"
    with pytest.raises(ValueError, match="depth must be uint16"):
        with SequenceWriter(target, 10, INTR) as w:
            w.append(rgb[0], depth[0], poses[0], True, 0.0)
            w.append(rgb[1], depth[1].astype(np.float32), poses[1], True, 0.1)
    assert not target.exists()
    assert os.listdir(tmp_path) == []  # no temporary folder left either


def test_rewrite_replaces_whole_store(tmp_path, rng):
    rgb, depth, poses, valid, times = make_frames(rng)
    p = write_sequence(tmp_path / "s.zarr", rgb, depth, poses, valid, times, INTR)
    write_sequence(p, rgb[:5], depth[:5], poses[:5], valid[:5], times[:5], INTR)
    assert len(open_sequence(p)) == 5
    assert sorted(os.listdir(tmp_path)) == ["s.zarr"]


def test_bad_inputs_to_writer(tmp_path, rng):
    rgb, depth, poses, valid, times = make_frames(rng)
    with pytest.raises(ValueError, match="poses must have shape"):
        write_sequence(tmp_path / "a.zarr", rgb, depth, poses[:, :3], valid, times, INTR)
    with pytest.raises(ValueError, match="strictly increasing"):
        write_sequence(tmp_path / "b.zarr", rgb, depth, poses, valid, times[::-1], INTR)
    bad = poses.copy()
    bad[0, :3, :3] *= 2
    with pytest.raises(ValueError, match="not a rigid transform"):
        write_sequence(tmp_path / "c.zarr", rgb, depth, bad, valid, times, INTR)
    assert os.listdir(tmp_path) == []


def test_truncated_store_is_detected(tmp_path, rng):
    rgb, depth, poses, valid, times = make_frames(rng)
    p = write_sequence(tmp_path / "s.zarr", rgb, depth, poses, valid, times, INTR, frames_per_shard=4)
    shard_dirs = sorted((p / "depth" / "c").iterdir())
    shutil.rmtree(shard_dirs[-1])
    with pytest.raises(SequenceFormatError, match="truncated: 2 of 3 chunk files"):
        open_sequence(p)


def test_damaged_shard_is_detected_on_read(tmp_path, rng):
    rgb, depth, poses, valid, times = make_frames(rng)
    p = write_sequence(tmp_path / "s.zarr", rgb, depth, poses, valid, times, INTR, frames_per_shard=4)
    shard = next(f for f in (p / "rgb" / "c" / "1").rglob("*") if f.is_file())
    size = shard.stat().st_size
    with open(shard, "r+b") as fh:
        fh.truncate(size // 2)
    seq = open_sequence(p)
    with pytest.raises(SequenceFormatError, match="damaged"):
        seq.rgb(5)


def test_foreign_and_missing_stores(tmp_path):
    g_ = zarr.open_group(str(tmp_path / "other.zarr"), mode="w", zarr_format=3)
    g_.attrs["format"] = "something-else"
    with pytest.raises(SequenceFormatError, match="foreign store"):
        open_sequence(tmp_path / "other.zarr")
    with pytest.raises(SequenceFormatError, match="no such sequence"):
        open_sequence(tmp_path / "missing.zarr")
    (tmp_path / "plain").mkdir()
    with pytest.raises(SequenceFormatError, match="not a zarr v3 store"):
        open_sequence(tmp_path / "plain")


def test_wrong_dtype_is_detected(tmp_path, rng):
    rgb, depth, poses, valid, times = make_frames(rng)
    p = write_sequence(tmp_path / "s.zarr", rgb, depth, poses, valid, times, INTR)
    grp = zarr.open_group(str(p), mode="r+")
    del grp["depth"]
    grp.create_array("depth", shape=(10, 32, 48), dtype="float32", chunks=(1, 32, 48))
    with pytest.raises(SequenceFormatError, match="'depth' has dtype float32"):
        open_sequence(p)
