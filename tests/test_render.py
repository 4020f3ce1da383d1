import cv2
import numpy as np
import pytest
import trimesh

from sixdof import geometry as g
from sixdof import meshes
from sixdof.camera import Intrinsics, normalized_rays
from sixdof.render import Light, get_renderer


@pytest.fixture(scope="module")
def renderer(data_dir):
    r = get_renderer()
    if not r.has_mesh("dragon"):
        r.add_mesh("dragon", meshes.load_mesh(data_dir / "objects/dragon/model.ply"))
    return r


def ray_cast_depth(mesh, T_obj_to_cam, intr):
    """Independent z-depth: trimesh ray casting through every pixel centre (OpenCV convention),
    keeping the nearest hit on a camera-facing triangle (what back-face culling draws)."""
    rays = normalized_rays(intr).reshape(-1, 2)
    dirs_cam = np.column_stack([rays, np.ones(len(rays))])
    T_cam_to_obj = g.inverse(T_obj_to_cam)
    origins = np.repeat(T_cam_to_obj[:3, 3][None], len(dirs_cam), axis=0)
    dirs = dirs_cam @ T_cam_to_obj[:3, :3].T
    loc, idx, tri = mesh.ray.intersects_location(origins, dirs, multiple_hits=True)
    front = np.einsum("ij,ij->i", mesh.face_normals[tri], dirs[idx]) < 0
    z_hit = g.transform_points(T_obj_to_cam, loc[front])[:, 2]
    z = np.full(len(dirs), np.inf)
    np.minimum.at(z, idx[front], z_hit)
    z[~np.isfinite(z)] = 0.0
    return z.reshape(intr.shape)


def test_depth_matches_ray_casting(renderer, data_dir):
    # geometry only, decimated, so that trimesh's (slow, pure numpy) ray casting stays quick
    src = meshes.load_mesh(data_dir / "objects/dragon/model.ply")
    mesh = meshes.decimate(trimesh.Trimesh(src.vertices, src.faces, process=False), 4000)
    renderer.add_mesh("dragon_geometry", mesh)
    intr = Intrinsics(300, 310, 79.5, 61.2, 160, 120)
    T = g.pose_from_euler([0.4, 0.8, 0.2], [0.01, -0.02, 0.5])
    res = renderer.render([("dragon_geometry", T)], intr)
    ref = ray_cast_depth(mesh, T, intr)
    both = (ref > 0) & (res.depth > 0)
    err = np.abs(ref - res.depth)[both]
    assert both.sum() > 2000
    assert np.median(err) < 5e-5          # metres: the same surface at the same pixel centres
    assert np.percentile(err, 95) < 1e-3  # under 1 mm (a half-pixel offset gives ~1.3 mm here)
    assert ((ref > 0) != (res.depth > 0)).mean() < 0.002
    assert np.array_equal(res.mask > 0, res.depth > 0)


def test_depth_is_metric_z():
    r = get_renderer()
    r.add_mesh("box_test", trimesh.creation.box((0.2, 0.2, 0.2)))
    intr = Intrinsics(200, 200, 63.5, 63.5, 128, 128)
    res = r.render([("box_test", g.make_pose(t_m=[0.0, 0.0, 0.8]))], intr)
    assert np.isclose(res.depth[64, 64], 0.7, atol=1e-5)  # front face at z = 0.8 - 0.1 m
    assert res.depth[0, 0] == 0 and res.mask[0, 0] == 0
    assert res.depth.dtype == np.float32 and res.rgb.dtype == np.uint8


def test_crop_equals_window_of_full_render(renderer):
    intr = Intrinsics(400, 400, 99.5, 99.5, 200, 200)
    T = g.pose_from_euler([1.0, 0.2, -0.3], [0.0, 0.0, 0.6])
    full = renderer.render([("dragon", T)], intr, rgb=False)
    crop = renderer.render_crop([("dragon", T)], intr, (50, 60, 80), 80, rgb=False)
    assert crop.depth.shape == (80, 80) and crop.rgb is None
    assert np.abs(crop.depth - full.depth[60:140, 50:130]).max() < 1e-5


def test_two_objects_mask_and_occlusion():
    r = get_renderer()
    r.add_mesh("front", trimesh.creation.box((0.1, 0.1, 0.02)))
    r.add_mesh("back", trimesh.creation.box((0.3, 0.3, 0.02)))
    intr = Intrinsics(200, 200, 63.5, 63.5, 128, 128)
    res = r.render([("back", g.make_pose(t_m=[0, 0, 1.0])), ("front", g.make_pose(t_m=[0, 0, 0.7]))], intr)
    assert res.mask[64, 64] == 2 and np.isclose(res.depth[64, 64], 0.69, atol=1e-5)
    assert res.mask[64, 64 + 20] == 1 and np.isclose(res.depth[64, 84], 0.99, atol=1e-5)
    assert set(np.unique(res.mask)) == {0, 1, 2}


def test_lighting_changes_colour_not_depth(renderer):
    intr = Intrinsics(300, 300, 63.5, 63.5, 128, 128)
    T = g.pose_from_euler([0.3, 0.5, 0.1], [0, 0, 0.5])
    a = renderer.render([("dragon", T)], intr)
    b = renderer.render([("dragon", T)], intr, light=Light(direction_cam=(1.0, 0.0, 0.2), intensity=6.0, ambient=0.1))
    assert np.array_equal(a.depth, b.depth)
    on = a.mask > 0
    assert np.abs(a.rgb[on].astype(int) - b.rgb[on].astype(int)).mean() > 5
    far = ~cv2.dilate(on.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    assert a.rgb[far].max() == 0  # background stays black (edges are anti-aliased)


def test_unknown_mesh_key(renderer):
    with pytest.raises(KeyError, match="not added"):
        renderer.render([("nope", np.eye(4))], Intrinsics(10, 10, 4.5, 4.5, 10, 10))


def test_a_render_does_not_depend_on_what_was_drawn_before(renderer):
    """The same call gives the same pixels whatever the renderer drew before: a larger image in
    between (which once left a viewport the next, smaller image was drawn into the corner of)
    changes nothing, for full renders and for tile atlases."""
    intr = Intrinsics(300, 300, 49.5, 49.5, 100, 100)
    big = Intrinsics(300, 300, 319.5, 319.5, 640, 640)  # more than 4x the area: always a new viewport
    poses = np.stack([g.pose_from_euler([0.3 + 0.1 * k, 0.5, 0.1], [0.01, -0.02, 0.5]) for k in range(9)])
    T = poses[0]
    renderer.render([("dragon", T)], big, rgb=False)
    first = renderer.render([("dragon", T)], intr)
    renderer.render([("dragon", T)], Intrinsics(300, 300, 74.5, 94.5, 150, 190))  # larger, < 4x the area
    again = renderer.render([("dragon", T)], intr)
    assert np.array_equal(first.depth, again.depth) and np.array_equal(first.rgb, again.rgb)
    renderer.render([("dragon", T)], big, rgb=False)
    first_tiles = renderer.render_tiles("dragon", poses[:4], [intr] * 4)
    renderer.render_tiles("dragon", poses, [intr] * 9)  # a 3 x 3 atlas, then 2 x 2 again
    again_tiles = renderer.render_tiles("dragon", poses[:4], [intr] * 4)
    for a, b in zip(first_tiles, again_tiles):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("device", ["0", "99"])
def test_the_egl_probe_agrees_with_pyrender(device):
    """The EGL probe (PyOpenGL alone, without importing pyrender) says yes exactly where
    pyrender's own offscreen renderer can make an EGL context: on this machine's first device,
    and not on a device it does not have."""
    import os
    import subprocess
    import sys

    from sixdof.render import _PROBES

    pyrender_probe = ("import os; os.environ['PYOPENGL_PLATFORM'] = 'egl'\n"
                      "import pyrender; r = pyrender.OffscreenRenderer(8, 8); r.delete()\n")
    env = {**os.environ, "EGL_DEVICE_ID": device}
    ours = subprocess.run([sys.executable, "-c", _PROBES["egl"]], capture_output=True, env=env, timeout=120)
    theirs = subprocess.run([sys.executable, "-c", pyrender_probe], capture_output=True, env=env, timeout=120)
    assert (ours.returncode == 0) == (theirs.returncode == 0), (ours.stderr[-300:], theirs.stderr[-300:])
    if device == "99":
        assert ours.returncode != 0


def test_meshes_at_one_distance_are_drawn_in_name_order():
    """pyrender draws far to near by the node origin's distance; ties (meshes at one origin) go by
    the mesh key, not by the set order of the nodes (their memory addresses), so a process's
    renders do not depend on what it drew before (sixdof.render._deterministic_draw_order)."""
    import pyrender
    import trimesh
    from pyrender.renderer import Renderer as PyrenderRenderer

    from sixdof import render

    render._deterministic_draw_order()
    render._deterministic_draw_order()  # idempotent
    scene = pyrender.Scene()
    scene.add(pyrender.PerspectiveCamera(yfov=1.0), pose=np.eye(4))
    box = pyrender.Mesh.from_trimesh(trimesh.creation.box())
    rng = np.random.default_rng(3)
    names = [f"m{v:04d}" for v in rng.permutation(9000)[:24]]
    for name in names:
        scene.add(box, name=name, pose=np.eye(4))
    far = np.eye(4)
    far[2, 3] = -5.0
    scene.add(box, name="zz_far", pose=far)
    order = [n.name for n in PyrenderRenderer._sorted_mesh_nodes(None, scene)]
    assert order == ["zz_far"] + sorted(names)
