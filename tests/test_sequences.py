import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import zarr

from sixdof import geometry as g
from sixdof.camera import Intrinsics
from sixdof.formats import read_json
from sixdof.sequences import SequenceFormatError, SequenceWriter, open_sequence, write_sequence
from sixdof.zarr_codecs import delta_decode, delta_encode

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


def test_axis_delta_known_answer_wraps_and_inverts(rng):
    x = np.array([[3, 250, 1], [0, 0, 255]], dtype=np.uint8)
    r = delta_encode(x, axis=1)
    # 250 - 3 = 247; 1 - 250 = -249 = 7 (mod 256); 255 - 0 = 255
    assert r.tolist() == [[3, 247, 7], [0, 0, 255]]
    assert np.array_equal(delta_decode(r, axis=1), x)
    assert delta_encode(x, axis=0).tolist() == [[3, 250, 1], [253, 6, 254]]
    for dtype, axis in ((np.uint8, 2), (np.uint16, 1), (np.uint16, 0)):
        y = rng.integers(0, np.iinfo(dtype).max, size=(4, 5, 3), dtype=dtype, endpoint=True)
        assert np.array_equal(delta_decode(delta_encode(y, axis), axis), y)
    with pytest.raises(TypeError, match="unsigned"):
        delta_encode(np.zeros(3, np.int16), 0)


def test_colour_array_is_sub_predicted_and_plain_zarr_reads_it(tmp_path, rng):
    """The store names its codec, and a process that imports only zarr reads the colour array: zarr
    loads ``sixdof.zarr_codecs`` alone through the package's ``zarr.codecs`` entry point."""
    rgb, depth, poses, valid, times = make_frames(rng)
    p = write_sequence(tmp_path / "s.zarr", rgb, depth, poses, valid, times, INTR, frames_per_shard=4)
    inner = read_json(p / "rgb" / "zarr.json")["codecs"][0]["configuration"]["codecs"]
    assert [c["name"] for c in inner] == ["sixdof.axis_delta", "bytes", "zstd"]
    assert inner[0]["configuration"] == {"axis": 2}
    assert zarr.open_group(str(p), mode="r").attrs["format_version"] == 2
    np.save(tmp_path / "rgb.npy", rgb)
    code = ("import sys, numpy as np, zarr; a = zarr.open_group(sys.argv[1], mode='r')['rgb'][...]; "
            "assert 'sixdof.sequences' not in sys.modules; sys.exit(0 if np.array_equal(a, np.load(sys.argv[2])) else 3)")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", code, str(p), str(tmp_path / "rgb.npy")], env=env,
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]


def test_format_version_1_stores_are_still_read(tmp_path, rng):
    rgb, depth, poses, valid, times = make_frames(rng)
    p = write_sequence(tmp_path / "v1.zarr", rgb, depth, poses, valid, times, INTR, frames_per_shard=4, format_version=1)
    inner = zarr.open_group(str(p), mode="r")["rgb"].metadata.to_dict()["codecs"][0]["configuration"]["codecs"]
    assert [c["name"] for c in inner] == ["bytes", "blosc"]
    seq = open_sequence(p)
    assert seq.attrs["format_version"] == 1 and np.array_equal(seq.rgb(slice(None)), rgb)
    with pytest.raises(ValueError, match="format_version 3"):
        write_sequence(tmp_path / "v3.zarr", rgb, depth, poses, valid, times, INTR, format_version=3)
    assert not (tmp_path / "v3.zarr").exists()


@pytest.mark.parametrize("configuration, message", [
    ({"axis": -1}, "axis must be a non-negative integer"),
    ({"axis": 2, "stride": 3}, "configuration must be"),
    (None, "unreadable metadata"),
])
def test_bad_codec_metadata_names_the_file(tmp_path, rng, configuration, message):
    rgb, depth, poses, valid, times = make_frames(rng)
    p = write_sequence(tmp_path / "s.zarr", rgb, depth, poses, valid, times, INTR)
    meta_path = p / "rgb" / "zarr.json"
    meta = read_json(meta_path)
    inner = meta["codecs"][0]["configuration"]["codecs"][0]
    if configuration is None:
        inner["name"] = "somebody.unknown_codec"
    else:
        inner["configuration"] = configuration
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(SequenceFormatError, match=message) as err:
        open_sequence(p)
    assert str(meta_path) in str(err.value)
