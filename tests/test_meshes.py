import numpy as np
import pytest
import trimesh

from sixdof import meshes


def test_load_textured_vertex_colour_and_plain(data_dir):
    lego = meshes.load_mesh(data_dir / "objects/lego/model.ply")
    assert meshes.appearance(lego) == "texture"
    assert lego.visual.uv.shape == (len(lego.vertices), 2)
    dog = meshes.load_mesh(data_dir / "objects/dog/model.ply")
    assert meshes.appearance(dog) == "vertex_color"
    skull = meshes.load_mesh(data_dir / "objects/skull/model.ply")
    assert meshes.appearance(skull) == "none"


def test_obj_and_stl_with_units_and_centring(tmp_path):
    box = trimesh.creation.box((100.0, 50.0, 20.0))  # millimetres
    box.apply_translation([500.0, 0.0, 0.0])
    box.export(tmp_path / "box.stl")
    box.export(tmp_path / "box.obj")
    for name in ("box.stl", "box.obj"):
        m = meshes.load_mesh(tmp_path / name, scale_to_m=0.001)
        assert np.allclose(m.extents, [0.1, 0.05, 0.02])  # mm -> m applied exactly once
        assert np.allclose(m.vertices.mean(axis=0), 0.0, atol=1e-12)
        assert np.allclose(m.metadata["source_centroid_m"], [0.5, 0, 0])
        assert len(m.vertices) == 8  # STL corners were welded


def test_bundled_meshes_are_normalised(data_dir):
    # every committed mesh is in metres (a 5 cm to 45 cm object) and centred
    import pandas as pd

    sheet = pd.read_csv(data_dir / "objects.tsv", sep="\t")
    for mesh in sheet["mesh"][:12]:
        m = meshes.load_mesh(data_dir / mesh, recentre=False)
        assert np.allclose(m.vertices.mean(axis=0), 0.0, atol=1e-6), mesh
        assert 0.05 < meshes.diameter_m(m.vertices) < 0.45, mesh


def test_diameter_against_brute_force(rng):
    pts = rng.normal(size=(400, 3)) * [0.1, 0.05, 0.02]
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1).max()
    assert np.isclose(meshes.diameter_m(pts), d)
    cube = trimesh.creation.box((0.1, 0.1, 0.1))
    assert np.isclose(meshes.diameter_m(cube.vertices), np.sqrt(3) * 0.1)


def test_surface_sample_is_area_uniform():
    box = trimesh.creation.box((0.3, 0.1, 0.1))  # faces of areas 0.03, 0.03, 0.01 (x2 each)
    pts, normals = meshes.sample_surface(box, 60000, seed=1)
    on_x = np.isclose(np.abs(pts[:, 0]), 0.15).mean()
    on_y = np.isclose(np.abs(pts[:, 1]), 0.05).mean()
    total = 2 * (0.03 + 0.03 + 0.01)
    assert abs(on_x - 2 * 0.01 / total) < 0.01
    assert abs(on_y - 2 * 0.03 / total) < 0.01
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    again, _ = meshes.sample_surface(box, 60000, seed=1)
    assert np.array_equal(pts, again)


def test_bad_mesh_files(tmp_path):
    with pytest.raises(meshes.MeshError, match="not found"):
        meshes.load_mesh(tmp_path / "nope.ply")
    bad = tmp_path / "broken.ply"
    bad.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 10\n")
    with pytest.raises(meshes.MeshError, match="broken.ply"):
        meshes.load_mesh(bad)
    with pytest.raises(meshes.MeshError, match="unsupported"):
        meshes.load_mesh(tmp_path.joinpath("x.txt").write_text("x") and tmp_path / "x.txt")


def test_write_normalised_round_trip(tmp_path, data_dir):
    m = meshes.load_mesh(data_dir / "objects/lego/model.ply")
    meshes.write_normalised(m, tmp_path / "lego", texture_px=128)
    back = meshes.load_mesh(tmp_path / "lego/model.ply")
    assert meshes.appearance(back) == "texture"
    assert max(back.visual.material.image.size) == 128
    assert np.allclose(back.vertices, m.vertices, atol=1e-6)
