import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))


def simulator_config(color_size, pivot_s: float) -> dict:
    """The ``simulate`` config section of the short sessions the unit tests simulate."""
    return {"color_size": list(color_size), "fps": 30, "vicon_rate_hz": 100, "markers_per_object": 7,
            "marker_diameter_mm": 3,
            "durations_s": {"stability": 0.3, "occlusion": 0.3, "interaction": 0.6, "objcal": 0.1,
                            "depth_target": 0.1, "checkerboard": 0.5, "pivot": pivot_s},
            "depth_target_distances_m": [0.7, 1.4]}


def small_sequence(path, rng, n: int = 6):
    """A small store of random frames (160 x 120), lego/occlusion_h_30, frame 2 without ground
    truth: the sequence the exchange and bad-input tests export and import."""
    from sixdof import geometry as g
    from sixdof.camera import Intrinsics
    from sixdof.sequences import write_sequence

    rgb = rng.integers(0, 256, size=(n, 120, 160, 3), dtype=np.uint8)
    depth = rng.integers(0, 3000, size=(n, 120, 160), dtype=np.uint16)
    poses = np.stack([g.pose_from_euler(rng.normal(size=3), [0.01 * i, 0.0, 0.6]) for i in range(n)])
    valid = np.ones(n, bool)
    valid[2] = False
    return write_sequence(path, rgb, depth, poses, valid, np.arange(n) / 30.0, Intrinsics(300.0, 300.0, 79.5, 59.5, 160, 120),
                          attrs={"object": "lego", "sequence": "occlusion_h_30", "scenario": "occlusion",
                                 "params": {"occlusion_percent": 30}})


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def data_dir():
    return ROOT / "data"


def run_snakemake(args, cwd=ROOT, check=True, timeout=1800):
    """Run the project's snakemake with ``args``; returns the CompletedProcess."""
    proc = subprocess.run([SNAKEMAKE, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed ({proc.returncode}):\n"
                             f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc


def workflow_copy(dst: Path) -> Path:
    """A copy of the workflow (not its results) at ``dst``, to run the DAG in."""
    dst.mkdir()
    for name in ("Snakefile", "rules", "workflow_scripts", "config", "config.yaml", "envs", "docs",
                 "profiles"):
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy2)(src, dst / name)
    os.symlink(ROOT / "data", dst / "data")
    return dst


@pytest.fixture
def workdir(tmp_path):
    return workflow_copy(tmp_path / "wf")


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The whole DAG run once on config/tiny.yaml, shared by a module's tests (which only add to
    it; the test that damages inputs comes last)."""
    wd = workflow_copy(tmp_path_factory.mktemp("tiny") / "wf")
    run_snakemake(["--cores", "2", "--configfile", "config/tiny.yaml"], cwd=wd)
    return wd


# choose the OpenGL platform once for the whole test session (subprocesses inherit it)
from sixdof.render import select_platform  # noqa: E402

select_platform()
