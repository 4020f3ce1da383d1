"""The catalogue of damaged and unusual inputs (issue 16), run through the real entry points.

Each case damages (or re-encodes) one file of a good input and states the outcome:

- ``reject``: the entry point raises, the message names the damaged file (its full path) and
  matches what is wrong, and the job's output does not exist afterwards;
- ``same``: the input is accepted and gives the same result as the clean one (BOM, CRLF, the
  authors' own layout, interleaved rows, ...).

Entry points: :func:`sixdof.capture.ingest_session` (a recorded session, as ``capture.source``
feeds it), :func:`sixdof.exchange.import_release`, :func:`sixdof.tracking.run_import_job`
(external predictions) and :func:`sixdof.tables.write_scores` (scoring a store),
:func:`sixdof.objects.read_objects_sheet`; the last tests run a few cases through the real DAG.
"""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from conftest import ROOT, run_snakemake, simulator_config, small_sequence, workflow_copy
from sixdof import capture, kinect, meshes, simulate, vicon
from sixdof import geometry as g
from sixdof.camera import Intrinsics
from sixdof.exchange import export_release, import_release, write_pose_csv
from sixdof.objects import read_objects_sheet
from sixdof.predictions import write_predictions
from sixdof.protocols import run_protocol
from sixdof.sequences import open_sequence, write_sequence
from sixdof.tables import write_scores
from sixdof.trackers import StaticTracker
from sixdof.tracking import run_import_job

CFG = simulator_config((320, 180), pivot_s=2.0)
SESSIONS = ("lego-interaction_hard", "lego-occlusion_h_30", "calib_pivot_0")
EVAL = {"failure": {"t_mm": 30.0, "r_deg": 20.0, "frames": 7}}


@pytest.fixture(scope="module")
def raw(tmp_path_factory, data_dir):
    root = tmp_path_factory.mktemp("raw")
    mesh = {"lego": meshes.load_mesh(data_dir / "objects/lego/model.ply")}
    for name in SESSIONS:
        simulate.simulate_session(name, root / "raw" / name, root / "truth" / name, root / f"{name}.png", 3, CFG, mesh)
    return root / "raw"


# ------------------------------------------------------------------------------ mutations
def text_edit(fn):
    """A mutation of one text file: ``fn(text) -> text`` (bytes in and out as UTF-8)."""
    def mutate(p: Path):
        p.write_bytes(fn(p.read_bytes().decode("utf-8")).encode("utf-8"))
    return mutate


def raw_bytes(fn):
    def mutate(p: Path):
        p.write_bytes(fn(p.read_bytes()))
    return mutate


def json_edit(fn):
    """A mutation of a JSON file through its parsed value (``fn`` edits it in place); written
    with ``allow_nan`` so that NaN and Infinity reach the reader as text."""
    def mutate(p: Path):
        d = json.loads(p.read_text())
        fn(d)
        p.write_text(json.dumps(d, indent=2))
    return mutate


def setter(*keys_and_value):
    *keys, value = keys_and_value

    def fn(d):
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value
    return fn


def deleter(key):
    return lambda d: d.pop(key)


bom = raw_bytes(lambda b: b"\xef\xbb\xbf" + b)
crlf = raw_bytes(lambda b: b.replace(b"\n", b"\r\n"))
bom_crlf = raw_bytes(lambda b: b"\xef\xbb\xbf" + b.replace(b"\n", b"\r\n"))


def vicon_cell(block: str, row: int, col: int, value: str):
    """Replace cell ``col`` of data row ``row`` of the ``Segments`` or ``Trajectories`` block."""
    def fn(text):
        lines = text.split("\n")
        start = lines.index(block) + 5
        cells = lines[start + row].split(",")
        cells[col] = value
        lines[start + row] = ",".join(cells)
        return "\n".join(lines)
    return text_edit(fn)


def vicon_line(block: str, offset: int, fn_line):
    """Edit line ``offset`` of a block (0 = its title, 1 = rate, 3 = header, 4 = units)."""
    def fn(text):
        lines = text.split("\n")
        k = lines.index(block) + offset
        lines[k] = fn_line(lines[k])
        return "\n".join(lines)
    return text_edit(fn)


def cut_last_cell(text):
    """The export cut inside its last cell: no final newline, the last value loses digits."""
    body = text.rstrip("\n")
    return body[:-3]


def swap_data_rows(text):
    lines = text.split("\n")
    k = lines.index("Segments") + 5
    lines[k], lines[k + 1] = lines[k + 1], lines[k]
    return "\n".join(lines)


def blank_frame_row(text):
    """A lost Vicon frame: every value cell of one row blank (the Nexus way)."""
    lines = text.split("\n")
    for block in ("Segments", "Trajectories"):
        k = lines.index(block) + 5 + 7
        cells = lines[k].split(",")
        lines[k] = ",".join(cells[:2] + [""] * (len(cells) - 2))
    return "\n".join(lines)


def interleave_timestamps(text):
    lines = text.rstrip("\n").split("\n")
    color = [ln for ln in lines[1:] if ln.startswith("color")]
    depth = [ln for ln in lines[1:] if ln.startswith("depth")]
    return "\n".join([lines[0]] + [x for pair in zip(color, depth) for x in pair]) + "\n"


def drop_stream(stream):
    return text_edit(lambda t: "\n".join(ln for ln in t.split("\n") if not ln.startswith(stream)))


def timestamps_line(k, fn_line):
    def fn(text):
        lines = text.split("\n")
        lines[k] = fn_line(lines[k])
        return "\n".join(lines)
    return text_edit(fn)


def png_as_8bit(p: Path):
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(p), (img // 16).clip(0, 255).astype(np.uint8))


def png_resized(p: Path):
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(p), cv2.resize(img, (img.shape[1] // 2, img.shape[0] // 2), interpolation=cv2.INTER_NEAREST))


def png_gray(p: Path):
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(p), img[..., 0])


def delete(p: Path):
    p.unlink()


# ------------------------------------------------------------ raw sessions through ingest
S, O, P = SESSIONS
VC, KC, TS, SJ = "vicon.csv", "kinect/calibration.json", "kinect/timestamps.csv", "session.json"
RAW_CASES = [
    # id, session, file, mutation, expected: "same" or a regex the message matches
    ("vicon-inf-marker-cell", S, VC, vicon_cell("Trajectories", 3, 4, "inf"), r"line \d+: column 5: 'inf' is not a finite"),
    ("vicon-nan-text-cell", S, VC, vicon_cell("Trajectories", 3, 4, "nan"), r"column 5: 'nan' is not a finite"),
    ("vicon-marker-1e9-mm", S, VC, vicon_cell("Trajectories", 3, 2, "1e9"), r"within \+-100000 \(mm"),
    ("vicon-angle-720-deg", S, VC, vicon_cell("Segments", 2, 2, "720.0"), r"within \+-360 \(deg"),
    ("vicon-last-row-cut", S, VC, text_edit(cut_last_cell), r"truncated inside this row \(no final newline\)"),
    ("vicon-non-numeric", S, VC, vicon_cell("Segments", 1, 3, "12.3.4"), r"column 4: non-numeric cell '12.3.4'"),
    ("vicon-frame-not-int", S, VC, vicon_cell("Segments", 1, 0, "x12"), r"frame number 'x12' is not an integer"),
    ("vicon-frames-swapped", S, VC, text_edit(swap_data_rows), r"frame numbers are not increasing"),
    ("vicon-extra-cell", S, VC, vicon_cell("Segments", 2, 3, "1,2"), r"cells, expected"),
    ("vicon-units-metres", S, VC, vicon_line("Trajectories", 4, lambda ln: ln.replace("mm", "m")), r"units must be"),
    ("vicon-bad-header", S, VC, vicon_line("Segments", 3, lambda ln: ln.replace("Frame,", "Frm,", 1)), r"expected 'Frame,Sub Frame"),
    ("vicon-rate-zero", S, VC, vicon_line("Segments", 1, lambda ln: "0"), r"capture rate 0.0 Hz"),
    ("vicon-rate-5khz", S, VC, vicon_line("Segments", 1, lambda ln: "5000"), r"capture rate 5000.0 Hz"),
    ("vicon-unnamed-group", S, VC, vicon_line("Segments", 2, lambda ln: ln.replace(":", "")), r"expected 'Subject:Name'"),
    ("vicon-object-missing", S, VC, text_edit(lambda t: t.replace("lego:", "lega:")), r"subject\(s\) \['lego'\] missing"),
    ("vicon-empty", S, VC, text_edit(lambda t: ""), r"empty file"),
    ("vicon-not-utf8", S, VC, raw_bytes(lambda b: b[:100] + b"\xff\xfe" + b[100:]), r"not UTF-8 text"),
    ("vicon-missing", S, VC, delete, r"Vicon CSV not found"),
    ("vicon-other-block", S, VC, vicon_line("Trajectories", 0, lambda ln: "Joints"), r"expected a 'Segments' or 'Trajectories' block"),
    ("vicon-bom", S, VC, bom, "same"),
    ("vicon-crlf", S, VC, crlf, "same"),
    ("vicon-bom-crlf", S, VC, bom_crlf, "same"),
    ("vicon-trailing-blank-lines", S, VC, text_edit(lambda t: t + "\n\n"), "same"),
    ("calib-nan-principal-point", S, KC, json_edit(setter("color", "cx", float("nan"))), r"line \d+: non-finite number NaN"),
    ("calib-infinite-focal", S, KC, json_edit(setter("depth", "fx", float("inf"))), r"non-finite number Infinity"),
    ("calib-cx-outside-image", S, KC, json_edit(setter("color", "cx", 400.0)), r"key 'color.cx': principal point 400.0 px outside"),
    ("calib-negative-focal", S, KC, json_edit(setter("color", "fy", -360.0)), r"key 'color.fy': .*minimum of 10"),
    ("calib-baseline-mm", S, KC, json_edit(lambda d: d["T_depth_to_color"][0].__setitem__(3, 51.5)), r"key 'T_depth_to_color\[0\]\[3\]'"),
    ("calib-baseline-long", S, KC, json_edit(lambda d: d["T_depth_to_color"][1].__setitem__(3, 0.24)
                                             or d["T_depth_to_color"][0].__setitem__(3, 0.24)), r"baseline 0.339\d* m, expected under 0.25"),
    ("calib-not-rigid", S, KC, json_edit(lambda d: d["T_depth_to_color"][0].__setitem__(0, 0.5)), r"not a rigid transform"),
    ("calib-tick-zero", S, KC, json_edit(setter("timestamp_tick_s", 0)), r"key 'timestamp_tick_s'.*minimum of 1e-09"),
    ("calib-tick-one-second", S, KC, json_edit(setter("timestamp_tick_s", 1.0)), r"key 'timestamp_tick_s'.*maximum of 0.01"),
    ("calib-depth-unit-m", S, KC, json_edit(setter("depth_unit", "m")), r"key 'depth_unit': 'mm' was expected"),
    ("calib-text-focal", S, KC, json_edit(setter("color", "fx", "540")), r"key 'color.fx': is not of type 'number'"),
    ("calib-float-width", S, KC, json_edit(setter("color", "width", 320.5)), r"key 'color.width': is not of type 'integer'"),
    ("calib-dist-4", S, KC, json_edit(setter("depth", "dist", [0.1, 0.2, 0.0, 0.0])), r"key 'depth.dist'"),
    ("calib-no-color", S, KC, json_edit(deleter("color")), r"key '\(top level\)': 'color' is a required property"),
    ("calib-bad-json", S, KC, text_edit(lambda t: t.replace('"depth_unit"', ',"depth_unit"')), r"line \d+ column \d+: not valid JSON"),
    ("calib-bom", S, KC, bom, "same"),
    ("calib-bom-crlf", S, KC, bom_crlf, "same"),
    ("ts-no-depth-rows", S, TS, drop_stream("depth"), r"no depth rows"),
    ("ts-no-color-rows", S, TS, drop_stream("color"), r"no color rows"),
    ("ts-index-gap", S, TS, timestamps_line(3, lambda ln: ln.replace(",2,", ",7,")), r"line 4: color index 7, expected 2"),
    ("ts-tick-float", S, TS, timestamps_line(2, lambda ln: ln + ".5"), r"line 3: index and ticks must be integers"),
    ("ts-unknown-stream", S, TS, timestamps_line(1, lambda ln: ln.replace("color", "infrared")), r"line 2: unknown stream 'infrared'"),
    ("ts-not-increasing", S, TS, timestamps_line(2, lambda ln: ln.rsplit(",", 1)[0] + ",1"), r"line 3: color timestamps not increasing"),
    ("ts-bad-header", S, TS, timestamps_line(0, lambda ln: "stream;index;ticks"), r"header must be 'stream,index,ticks'"),
    ("ts-two-cells", S, TS, timestamps_line(1, lambda ln: ln.rsplit(",", 1)[0]), r"line 2: expected 3 cells, got 2"),
    ("ts-bom", S, TS, bom, "same"),
    ("ts-crlf", S, TS, crlf, "same"),
    ("ts-interleaved", S, TS, text_edit(interleave_timestamps), "same"),
    ("frames-png-missing", S, "kinect/depth/000005.png", delete, r"5 frames present|17 frames present"),
    ("frames-depth-8bit", S, "kinect/depth/000004.png", png_as_8bit, r"depth frame must be 16-bit"),
    ("frames-depth-size", S, "kinect/depth/000004.png", png_resized, r"depth frame is \(212, 256\), calibration says \(424, 512\)"),
    ("frames-color-gray", S, "kinect/color/000002.png", png_gray, r"colour frame must be 8-bit RGB"),
    ("frames-color-corrupt", S, "kinect/color/000003.png", raw_bytes(lambda b: b"not a png"), r"unreadable or missing colour PNG"),
    ("session-other-sequence", O, SJ, json_edit(setter("sequence", "occlusion_h_75")),
     r"key 'sequence': 'occlusion_h_75' does not match the folder name 'lego-occlusion_h_30'"),
    ("session-other-session", O, SJ, json_edit(setter("session", "lego-occlusion_h_75")), r"key 'session': .* does not match the folder"),
    ("session-unknown-kind", O, SJ, json_edit(setter("kind", "turntable")), r"key 'kind': is not one of"),
    ("session-wrong-kind", O, SJ, json_edit(setter("kind", "objcal")), r"key 'kind': 'objcal', but the folder name .* 'sequence' session"),
    ("session-missing-kind", O, SJ, json_edit(deleter("kind")), r"'kind' is a required property"),
    ("session-other-object", O, SJ, json_edit(setter("object", "dog")), r"key 'object': 'dog' does not match"),
    ("session-other-scenario", O, SJ, json_edit(setter("scenario", "interaction")), r"key 'scenario': 'interaction', but"),
    ("session-other-percent", O, SJ, json_edit(setter("params", "occlusion_percent", 75)), r"key 'params.occlusion_percent': 75"),
    ("session-nan-rate", O, SJ, json_edit(setter("vicon_rate_hz", float("nan"))), r"non-finite number NaN"),
    ("session-bad-json", O, SJ, text_edit(lambda t: t[:-5]), r"not valid JSON"),
    ("session-missing", O, SJ, delete, r"session description not found"),
    ("session-bom-crlf", O, SJ, bom_crlf, "same"),
    ("pivot-corner-out-of-board", P, SJ, json_edit(setter("corner_index", 40)), r"key 'corner_index': 40, expected below 40"),
    ("pivot-probe-length-mm", P, SJ, json_edit(setter("probe", "length_m", 150)), r"key 'probe.length_m'.*maximum of 1.0"),
    ("pivot-board-square-mm", P, SJ, json_edit(setter("board", "square_m", 30)), r"key 'board.square_m'"),
]


def _digest(session_dir: Path) -> dict:
    """What the calibration stages read of a session, for the ``same`` cases."""
    out = {"info": capture.session_info(session_dir)}
    log = vicon.read_vicon_csv(session_dir / "vicon.csv")
    out["vicon"] = (log.rate_hz, log.frames.tolist(), {k: np.nan_to_num(v, nan=-1).tolist() for k, v in log.segments.items()},
                    {k: np.nan_to_num(v, nan=-1).tolist() for k, v in log.markers.items()})
    if (session_dir / "kinect").is_dir():
        rec = kinect.open_recording(session_dir)
        out["kinect"] = (rec.calibration.to_dict(), {k: v.tolist() for k, v in rec.times_s.items()})
    return out


@pytest.mark.parametrize("case", RAW_CASES, ids=[c[0] for c in RAW_CASES])
def test_raw_session_case(case, raw, tmp_path):
    name, session, rel, mutate, expect = case
    d = tmp_path / name.split("-")[0] / session
    shutil.copytree(raw / session, d)
    mutate(d / rel)
    out = tmp_path / "ingest.json"
    if expect == "same":
        capture.ingest_session(d, out)
        clean = tmp_path / "clean.json"
        capture.ingest_session(raw / session, clean)
        assert json.loads(out.read_text()) == json.loads(clean.read_text())
        assert _digest(d) == _digest(raw / session)
        return
    with pytest.raises(ValueError) as exc:
        capture.ingest_session(d, out)
    msg = str(exc.value)
    named = d / rel if (d / rel).exists() or rel != "kinect/depth/000005.png" else d / "kinect" / "depth"
    assert str(named) in msg, f"message does not name {named}: {msg}"
    assert re.search(expect, msg), msg
    assert not out.exists() and not list(tmp_path.glob(".ingest.json*"))


def test_a_batch_names_every_damaged_session(raw, tmp_path):
    """:func:`sixdof.capture.ingest_sessions` checks every session of a batch after one fails:
    its error names each damaged session's file; the good sessions' summaries are those of
    :func:`sixdof.capture.ingest_session` (Snakemake removes a failed job's outputs)."""
    for session in SESSIONS:
        shutil.copytree(raw / session, tmp_path / session)
    json_edit(setter("sequence", "occlusion_h_75"))(tmp_path / S / SJ)
    vicon_cell("Trajectories", 3, 4, "inf")(tmp_path / P / VC)
    outs = [tmp_path / f"{s}.json" for s in SESSIONS]
    with pytest.raises(ValueError, match="2 of 3 sessions failed their checks") as exc:
        capture.ingest_sessions([tmp_path / s for s in SESSIONS], outs)
    assert f"{tmp_path / S / SJ}: key 'sequence'" in str(exc.value) and f"{tmp_path / P / VC}, line" in str(exc.value)
    assert not outs[0].exists() and not outs[2].exists()
    assert json.loads(outs[1].read_text()) == capture.ingest_session(raw / O, tmp_path / "alone.json")
    with pytest.raises(ValueError, match="3 sessions but 2 summary outputs"):
        capture.ingest_sessions([tmp_path / s for s in SESSIONS], outs[:2])


def test_vicon_lost_frame_row_is_a_gap(raw, tmp_path):
    """A lost Vicon frame (a row of blank cells) reads as a gap of every subject on that frame."""
    d = tmp_path / S
    shutil.copytree(raw / S, d)
    text_edit(blank_frame_row)(d / VC)
    log, clean = vicon.read_vicon_csv(d / VC), vicon.read_vicon_csv(raw / S / VC)
    assert np.isnan(log.segment("lego")[7]).all() and np.isnan(log.markers["lego:M1"][7]).all()
    keep = np.arange(len(log.frames)) != 7
    assert np.array_equal(log.segment("lego")[keep], clean.segment("lego")[keep], equal_nan=True)


# -------------------------------------------------------------------------- release import
INTR = Intrinsics(300.0, 300.0, 79.5, 59.5, 160, 120)


@pytest.fixture
def release(tmp_path, rng):
    return export_release(small_sequence(tmp_path / "src.zarr", rng), tmp_path / "release")


def _npy_edit(fn):
    def mutate(p: Path):
        a = np.load(p)
        np.save(p, fn(a.copy()))
    return mutate


def _row_set(i, j, v):
    def fn(a):
        a[i, j] = v
        return a
    return fn


def _authors_way(cam_path: Path):
    """The authors' own writing: no meta_data.json, a null distortion."""
    d = cam_path.parent
    (d / "meta_data.json").unlink()
    cam = json.loads((d / "camera.json").read_text())
    cam["distortion"] = None
    (d / "camera.json").write_text(json.dumps(cam))


def _pickled(p: Path):
    np.save(p, np.array([{"a": 1}], dtype=object), allow_pickle=True)


RELEASE_CASES = [
    ("poses-one-short", "poses.npy", _npy_edit(lambda a: a[:-1]), r"5 poses, but .* holds 6 frames"),
    ("poses-nan-unlisted", "poses.npy", _npy_edit(_row_set(4, 3, np.nan)), r"row 4: non-finite pose values"),
    ("poses-inf", "poses.npy", _npy_edit(_row_set(1, 7, np.inf)), r"row 1: non-finite"),
    ("poses-not-rigid", "poses.npy", _npy_edit(_row_set(3, 0, 2.0)), r"row 3: not a rigid transform"),
    ("poses-wrong-shape", "poses.npy", _npy_edit(lambda a: a[:, :12]), r"expected shape \(N, 16\)"),
    ("poses-pickled", "poses.npy", _pickled, r"not a readable .npy array|expected shape"),
    ("poses-not-npy", "poses.npy", raw_bytes(lambda b: b"garbage"), r"not a readable .npy array"),
    ("poses-missing", "poses.npy", delete, r"poses.npy: not found"),
    ("depth-8bit", "3d.png", png_as_8bit, r"depth PNG must be 16-bit single channel \(mm\), got uint8"),
    ("depth-wrong-size", "4d.png", png_resized, r"80x60 pixels, camera.json says 160x120"),
    ("color-gray", "1.png", png_gray, r"colour PNG must be 8-bit RGB"),
    ("color-corrupt", "2.png", raw_bytes(lambda b: b[:40]), r"unreadable or missing PNG"),
    ("png-missing", "5.png", delete, r"missing \(5 colour and 6 depth PNGs"),
    ("meta-invalid-json", "meta_data.json", text_edit(lambda t: t.replace("{", "{,", 1)), r"not valid JSON"),
    ("meta-other-sequence", "meta_data.json", json_edit(setter("sequence", "occlusion_h_75")), r"key 'sequence': 'occlusion_h_75' does not match"),
    ("meta-other-object", "meta_data.json", json_edit(setter("object", "dog")), r"key 'object': 'dog' does not match"),
    ("meta-timestamps-short", "meta_data.json", json_edit(lambda d: d["timestamps_s"].pop()), r"key 'timestamps_s': 5 values for 6"),
    ("meta-timestamps-back", "meta_data.json", json_edit(lambda d: d["timestamps_s"].__setitem__(3, 0.0)), r"key 'timestamps_s\[3\]'"),
    ("meta-invalid-out-of-range", "meta_data.json", json_edit(lambda d: d["invalid_frames"].append(9)), r"invalid_frames\[1\]'.*frame 9"),
    ("meta-fps-nan", "meta_data.json", json_edit(setter("fps", float("nan"))), r"non-finite number NaN"),
    ("camera-text-focal", "camera.json", json_edit(setter("focalX", "300")), r"key 'focalX': is not of type 'number'"),
    ("camera-nan-center", "camera.json", json_edit(setter("centerY", float("nan"))), r"non-finite number NaN"),
    ("camera-center-outside", "camera.json", json_edit(setter("centerX", 500.0)), r"key 'centerX': principal point 500.0 px outside"),
    ("camera-no-width", "camera.json", json_edit(deleter("width")), r"'width' is a required property"),
    ("camera-missing", "camera.json", delete, r"camera description not found"),
    ("camera-bom-crlf", "camera.json", bom_crlf, "same"),
    ("meta-bom", "meta_data.json", bom, "same"),
    ("authors-way", "camera.json", _authors_way, "same-but-meta"),
]


def _store_digest(p):
    s = open_sequence(p)
    return (s.rgb(slice(None)).tobytes(), s.depth_mm(slice(None)).tobytes(), s.poses.tobytes(), s.valid.tobytes(),
            s.object, s.name, s.intrinsics)


@pytest.mark.parametrize("case", RELEASE_CASES, ids=[c[0] for c in RELEASE_CASES])
def test_release_case(case, release, tmp_path):
    name, rel, mutate, expect = case
    clean = tmp_path / "clean.zarr"
    import_release(release, clean)
    d = tmp_path / "damaged" / release.name
    shutil.copytree(release, d)
    mutate(d / rel)
    out = tmp_path / "out" / "seq.zarr"
    if expect.startswith("same"):
        import_release(d, out)
        a, b = _store_digest(out), _store_digest(clean)
        if expect == "same":
            assert a == b and np.array_equal(open_sequence(out).timestamps, open_sequence(clean).timestamps)
        else:  # no meta_data.json: no list of invalid frames, times from the frame rate
            keep = open_sequence(clean).valid
            assert a[:2] == b[:2] and a[4:] == b[4:]
            assert np.array_equal(open_sequence(out).poses[keep], open_sequence(clean).poses[keep])
        return
    with pytest.raises(ValueError) as exc:
        import_release(d, out)
    msg = str(exc.value)
    assert str(d / rel) in msg or (rel == "poses.npy" and str(d / rel) in msg), msg
    assert re.search(expect, msg), msg
    assert not out.exists() and not list(out.parent.glob(".*")) if out.parent.exists() else True


def test_release_nan_pose_listed_invalid_is_an_invalid_frame(release, tmp_path):
    """A NaN pose on a frame meta_data.json lists as invalid is accepted: that frame has no truth."""
    _npy_edit(_row_set(2, 0, np.nan))(release / "poses.npy")
    s = open_sequence(import_release(release, tmp_path / "x.zarr"))
    assert s.valid.tolist() == [True, True, False, True, True, True]


# ------------------------------------------------------------------ external predictions
def _moving_gt(n):
    return np.stack([g.pose_from_euler([0.0, 0.02 * i, 0.0], [0.004 * i, 0.0, 0.8]) for i in range(n)])


@pytest.fixture
def scored_store(tmp_path):
    n = 40
    gt = _moving_gt(n)
    return write_sequence(tmp_path / "lego" / "interaction_hard.zarr", np.zeros((n, 16, 16, 3), np.uint8),
                          np.zeros((n, 16, 16), np.uint16), gt, np.ones(n, bool), np.arange(n) / 30.0,
                          Intrinsics(20.0, 20.0, 7.5, 7.5, 16, 16),
                          attrs={"object": "lego", "sequence": "interaction_hard", "scenario": "interaction",
                                 "params": {"motion": "hard"}})


def _import(store, csv_path, out):
    run_import_job({"name": "ext"}, [store], [csv_path], [out], EVAL)


def _csv_of_poses(path, poses):
    write_pose_csv(path, g.opencv_to_opengl(poses))


def _good_csv(path, store):
    """The authors' protocol run by a constant-pose tracker, written as they write it."""
    s = open_sequence(store)
    res = run_protocol(StaticTracker(), _frames(len(s)), s.poses, s.valid, "failures")
    _csv_of_poses(path, res["pose"])
    return res


def _frames(n):
    from sixdof.trackers import Frame

    return [Frame(i, None, None, None, i / 30.0) for i in range(n)]


def _csv_text(fn):
    def mutate(p):
        lines = p.read_text().split("\n")
        fn(lines)
        p.write_text("\n".join(lines))
    return mutate


PREDICTION_CASES = [
    ("pred-17-values", _csv_text(lambda ls: ls.__setitem__(3, ls[3] + ",1.0")), r"line 4: 17 values, expected 16"),
    ("pred-15-values", _csv_text(lambda ls: ls.__setitem__(5, ls[5].rsplit(",", 1)[0])), r"line 6: 15 values, expected 16"),
    ("pred-text", _csv_text(lambda ls: ls.__setitem__(2, "abc," + ls[2].split(",", 1)[1])), r"line 3, column 1: 'abc' is not a number"),
    ("pred-inf", _csv_text(lambda ls: ls.__setitem__(4, "inf," + ls[4].split(",", 1)[1])), r"line 5, column 1: 'inf'"),
    ("pred-partial-nan", _csv_text(lambda ls: ls.__setitem__(4, "nan," + ls[4].split(",", 1)[1])), r"16 NaN for a lost frame"),
    ("pred-one-short", _csv_text(lambda ls: ls.pop(6)), r"39 poses for a sequence of 40 frames"),
    ("pred-not-rigid", _csv_text(lambda ls: ls.__setitem__(8, "3.0," + ls[8].split(",", 1)[1])), r"frame 7 \(data row 8\) is not a rigid"),
    ("pred-empty", _csv_text(lambda ls: ls.__delitem__(slice(1, None))), r"no pose rows"),
    ("pred-bom-crlf", bom_crlf, "same"),
]


@pytest.mark.parametrize("case", PREDICTION_CASES, ids=[c[0] for c in PREDICTION_CASES])
def test_prediction_case(case, scored_store, tmp_path):
    name, mutate, expect = case
    csv_path = tmp_path / "prediction_pose.csv"
    _good_csv(csv_path, scored_store)
    clean_out = tmp_path / "clean.parquet"
    _import(scored_store, csv_path, clean_out)
    mutate(csv_path)
    out = tmp_path / "pred.parquet"
    if expect == "same":
        _import(scored_store, csv_path, out)
        a = write_scores("ext", [out], [scored_store], tmp_path / "a.parquet")
        b = write_scores("ext", [clean_out], [scored_store], tmp_path / "b.parquet")
        assert a.equals(b)
        return
    with pytest.raises(ValueError) as exc:
        _import(scored_store, csv_path, out)
    assert str(csv_path) in str(exc.value) and re.search(expect, str(exc.value)), str(exc.value)
    assert not out.exists()


def _score_csv(store, poses, tmp_path, tag):
    csv_path, out = tmp_path / f"{tag}.csv", tmp_path / f"{tag}.parquet"
    _csv_of_poses(csv_path, poses)
    _import(store, csv_path, out)
    return write_scores("ext", [out], [store], tmp_path / f"{tag}-scores.parquet")


def test_a_lost_frame_is_never_scored_as_a_pose(scored_store, tmp_path):
    """The same lost frames written as far-away poses and as NaN rows score alike: both count as
    failures and raise the median; NaN never hides them (issue 16's first class)."""
    s = open_sequence(scored_store)
    gt = s.poses.copy()
    far = gt.copy()
    far[5:30, :3, 3] += 0.5                      # lost: half a metre off
    nan = gt.copy()
    nan[5:30] = np.nan                           # lost: the documented marker
    a, b = _score_csv(scored_store, far, tmp_path, "far"), _score_csv(scored_store, nan, tmp_path, "nan")
    assert a["failures"].iloc[0] == b["failures"].iloc[0] >= 1
    assert np.median(a["mm"]) > 100 and np.median(b["mm"]) == np.inf
    assert len(a) == len(b) == 25                # no frame dropped (the others equal the truth: resets)
    # a file of NaN only keeps its sequence in the scores, every frame lost, with failures
    c = _score_csv(scored_store, np.full_like(gt, np.nan), tmp_path, "all")
    assert len(c) == 40 and c["failures"].iloc[0] >= 4 and np.isinf(c["mm"]).all()


# ------------------------------------------------------------------------- sequence stores
@pytest.fixture
def pred_for_store(scored_store, tmp_path):
    s = open_sequence(scored_store)
    res = run_protocol(StaticTracker(), _frames(len(s)), s.poses, s.valid, "failures")
    p = tmp_path / "static.parquet"
    write_predictions(p, res, s.timestamps, {"name": "static", "object": s.object, "sequence": s.name})
    return p


@pytest.mark.parametrize("array", ["valid", "poses", "timestamps", "rgb", "depth"])
def test_store_with_a_missing_chunk_is_rejected_before_scoring(array, scored_store, pred_for_store, tmp_path):
    chunk = sorted(p for p in (scored_store / array / "c").rglob("*") if p.is_file())[0]
    chunk.unlink()
    out = tmp_path / "scores.parquet"
    with pytest.raises(ValueError, match=rf"{re.escape(str(scored_store))}: array '{array}' is truncated"):
        write_scores("static", [pred_for_store], [scored_store], out)
    assert not out.exists()


def test_pair_store_with_a_missing_chunk_is_rejected(tmp_path):
    from sixdof.synth import PairSpec, open_pairs, synthesize

    spec = PairSpec(crop_px=32)
    p = synthesize(tmp_path / "p.zarr", "lego", ROOT / "data/objects/lego/model.ply", 0.12, 8, spec, seed=1,
                   chunk_pairs=4, shard_chunks=1)
    assert p["n_pairs"] == 8
    open_pairs(tmp_path / "p.zarr")
    sorted(f for f in (tmp_path / "p.zarr" / "label" / "c").rglob("*") if f.is_file())[-1].unlink()
    with pytest.raises(ValueError, match=r"p.zarr: array 'label' is truncated: 1 of 2"):
        open_pairs(tmp_path / "p.zarr")


# ---------------------------------------------------------------------------- objects sheet
def test_objects_sheet_with_bom_and_crlf_reads_the_same(tmp_path):
    sheet = ROOT / "data/objects.tsv"
    copy = tmp_path / "objects.tsv"
    copy.write_bytes(b"\xef\xbb\xbf" + sheet.read_bytes().replace(b"\n", b"\r\n"))
    (tmp_path / "objects").symlink_to(ROOT / "data/objects")
    a, b = read_objects_sheet(sheet), read_objects_sheet(copy)
    assert a.drop(columns="mesh_path").equals(b.drop(columns="mesh_path"))


# ----------------------------------------------------------------------- through the DAG
@pytest.mark.workflow
def test_a_few_cases_through_the_real_dag(raw, tmp_path, data_dir):
    """A recorded-sessions folder (``capture.source``, one object's interaction sequences and its
    object calibration) with two damaged sessions: the object's ingest job fails, names both
    damaged files in its log and leaves none of its outputs; repaired, with one session saved with
    a BOM and CRLF line ends, the batch ingests, that session to the same summary as the clean
    one; a config value out of range stops the dry run."""
    wd = workflow_copy(tmp_path / "wf")
    src, pristine = tmp_path / "recorded", tmp_path / "pristine"
    mesh = {"lego": meshes.load_mesh(data_dir / "objects/lego/model.ply")}
    others = ["lego-objcal"] + [f"lego-interaction_{k}" for k in ("translation", "rotation", "full")]
    for name in others:
        simulate.simulate_session(name, pristine / name, tmp_path / "truth" / name, tmp_path / f"{name}.png", 3, CFG,
                                  mesh)
    shutil.copytree(raw / S, pristine / S)
    shutil.copytree(pristine, src)
    rot, full = "lego-interaction_rotation", "lego-interaction_full"
    json_edit(setter("sequence", "occlusion_h_75"))(src / rot / SJ)
    vicon_cell("Trajectories", 3, 4, "inf")(src / full / VC)
    cfg = yaml.safe_load((ROOT / "config/tiny.yaml").read_text())
    cfg["capture"]["source"] = str(src)
    cfg["capture"]["scenarios"] = ["interaction"]
    (wd / "real.yaml").write_text(yaml.safe_dump(cfg))
    batch = [f"results/ingest/{n}.json" for n in others + [S]]
    proc = run_snakemake([f"results/ingest/{S}.json", "--cores", "1", "--configfile", "real.yaml"], cwd=wd, check=False)
    assert proc.returncode != 0 and not any((wd / f).exists() for f in batch)
    log = (wd / "logs/ingest/lego.log").read_text()
    assert "2 of 5 sessions failed their checks" in log
    assert f"{src / rot / SJ}: key 'sequence': 'occlusion_h_75' does not match the folder name" in log
    assert f"{src / full / VC}, line" in log
    for name in (rot, full):
        shutil.rmtree(src / name)
        shutil.copytree(pristine / name, src / name)
    bom_crlf(src / S / KC)
    run_snakemake([f"results/ingest/{S}.json", "--cores", "1", "--configfile", "real.yaml"], cwd=wd)
    assert all((wd / f).is_file() for f in batch)
    clean = capture.ingest_session(pristine / S, tmp_path / "clean.json")
    assert json.loads((wd / f"results/ingest/{S}.json").read_text()) == clean
    cfg["evaluate"] = {**cfg.get("evaluate", {}), "reset_every": 0}
    (wd / "bad.yaml").write_text(yaml.safe_dump(cfg))
    proc = run_snakemake(["-n", "--configfile", "bad.yaml"], cwd=wd, check=False)
    assert proc.returncode != 0 and "reset_every" in proc.stdout + proc.stderr


def test_a_depth_camera_mounted_upside_down_is_accepted(raw, tmp_path):
    """Valid real-world values near the bounds are not rejected: a depth camera rolled 180 degrees
    (rotation entries of -1) with a 5 cm baseline, a 100 ns tick (the Windows SDK's)."""
    d = tmp_path / S
    shutil.copytree(raw / S, d)
    T = np.diag([-1.0, -1.0, 1.0, 1.0])
    T[:3, 3] = [0.05, 0.0, 0.0]
    json_edit(lambda c: c.update(T_depth_to_color=T.tolist(), timestamp_tick_s=1e-7))(d / KC)
    c = kinect.read_calibration(d / KC)
    assert np.allclose(c.T_depth_to_color, T) and c.tick_s == 1e-7


def test_a_full_disk_while_packaging_leaves_no_store(tmp_path, rng, monkeypatch):
    """The disk fills in the middle of a store (the real drill mounts a small tmpfs:
    scripts/reliability_drills.py, disk_full): the writer raises an OSError that names the store
    and the array it could not write, and leaves neither the store nor its temporary folder."""
    import errno

    import zarr.storage._local as local

    real, calls = local._put, {"n": 0}

    def put(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 6:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(local, "_put", put)
    n = 40
    out = tmp_path / "lego" / "stability_near_1.zarr"
    with pytest.raises(OSError, match=rf"{re.escape(str(out))}: cannot write .*No space left on device.*removed"):
        write_sequence(out, rng.integers(0, 255, (n, 120, 160, 3), dtype=np.uint8),
                       rng.integers(0, 3000, (n, 120, 160), dtype=np.uint16), np.tile(np.eye(4), (n, 1, 1)),
                       np.ones(n, bool), np.arange(n) / 30.0, INTR, frames_per_shard=4)
    assert calls["n"] > 6 and list((tmp_path / "lego").iterdir()) == []


def test_a_packaging_batch_needs_one_of_each_output_per_sequence(tmp_path):
    """One object's packaging job (rule package_object) with a seed missing: refused before any
    sequence is read or written, naming what it counted."""
    from sixdof.packaging import package_object_job

    raw = [tmp_path / "lego-occlusion_0", tmp_path / "lego-occlusion_15"]
    outs = [[tmp_path / f"o{k}{ext}" for k in range(2)] for ext in (".zarr", ".npz", ".png")]
    with pytest.raises(ValueError, match="2 raw folders.*2 stores.*1 seeds: one of each per sequence"):
        package_object_job(raw, [tmp_path / "a.parquet", tmp_path / "b.parquet"], "k.json", "s.json", "d.json", "o.json",
                           "m.ply", *outs, seeds=[1])
    assert not any(tmp_path.glob("o*"))


def test_a_tracking_job_refuses_a_sequence_sheet_that_does_not_match_its_stores(tmp_path):
    """The tracking jobs name an object's stores by its sequence sheet (rule package_object writes
    it after the stores): a sheet that is not one, a sequence it lacks, a store gone since and a
    store rewritten with other frames are each refused, naming the sheet and what is wrong."""
    from sixdof.packaging import sequence_sheet, sheet_stores

    rng = np.random.default_rng(0)
    stores = []
    for name, n in (("occlusion_0", 6), ("occlusion_h_15", 4)):
        stores.append(tmp_path / "lego" / f"{name}.zarr")
        write_sequence(stores[-1], rng.integers(0, 255, (n, 120, 160, 3), dtype=np.uint8),
                       rng.integers(0, 3000, (n, 120, 160), dtype=np.uint16), np.tile(np.eye(4), (n, 1, 1)),
                       np.ones(n, bool), np.arange(n) / 30.0, INTR, attrs={"object": "lego", "sequence": name,
                                                                            "scenario": "occlusion", "fps": 30})
    sheet = tmp_path / "lego" / "sequences.csv"
    sequence_sheet(stores, sheet)
    names = ["occlusion_0", "occlusion_h_15"]
    assert sheet_stores(sheet, "lego", names[::-1]) == [str(s) for s in stores[::-1]]
    with pytest.raises(ValueError, match=rf"{re.escape(str(sheet))}: no sequence 'occlusion_v_15' of object 'lego'"):
        sheet_stores(sheet, "lego", names + ["occlusion_v_15"])
    with pytest.raises(ValueError, match="no sequence 'occlusion_0' of object 'dog'"):
        sheet_stores(sheet, "dog", names)
    bad = tmp_path / "bad.csv"
    bad.write_text("object,sequence\nlego,occlusion_0\n")
    with pytest.raises(ValueError, match=rf"{re.escape(str(bad))}: not a sequence sheet: no column scenario, frames"):
        sheet_stores(bad, "lego", names)
    bad.write_text(sheet.read_text() + sheet.read_text().splitlines()[1] + "\n")
    with pytest.raises(ValueError, match="sequence listed twice: occlusion_0"):
        sheet_stores(bad, "lego", names)
    n = 3
    write_sequence(stores[1], rng.integers(0, 255, (n, 120, 160, 3), dtype=np.uint8),
                   rng.integers(0, 3000, (n, 120, 160), dtype=np.uint16), np.tile(np.eye(4), (n, 1, 1)),
                   np.ones(n, bool), np.arange(n) / 30.0, INTR, attrs={"object": "lego", "sequence": names[1]})
    with pytest.raises(ValueError, match=r"occlusion_h_15.zarr holds 3 frames, the sheet says 4: package lego again"):
        sheet_stores(sheet, "lego", names)
    shutil.rmtree(stores[0])
    with pytest.raises(ValueError, match=r"the store of lego/occlusion_0, .*occlusion_0.zarr, does not exist"):
        sheet_stores(sheet, "lego", names)
