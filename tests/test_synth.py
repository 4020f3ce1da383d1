"""Training pairs: samplers, crops, the tile atlas, shading, statistics, the pair store."""
import cv2
import numpy as np
import pytest
import trimesh
from scipy import stats

from sixdof.camera import Intrinsics, crop_image, object_crop_window
from sixdof.geometry import apply_pose_change, make_pose, pose_change_between, random_rotations
from sixdof.synth import (
    SYNTH_CAMERA,
    HandSprites,
    PairSpec,
    channel_sums,
    crop_windows,
    decode_labels,
    depth_normals,
    edge_occluder,
    encode_labels,
    hand_sprite_bank,
    hold_batch,
    kinect_depth_resolution,
    make_pairs,
    occlude_batch,
    open_pairs,
    relative_depth,
    sample_directions,
    sample_pose_changes,
    shade,
    sphere_poses,
    stats_from_sums,
    surface_pixels,
    synthesize,
)


def test_directions_are_uniform_on_the_sphere(rng):
    d = sample_directions(rng, 20000)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.abs(d.mean(axis=0)).max() < 0.02
    assert np.abs(d.T @ d / len(d) - np.eye(3) / 3).max() < 0.01       # isotropic second moment
    assert stats.kstest(d[:, 2], "uniform", args=(-1, 2)).pvalue > 1e-3  # Archimedes: z ~ U(-1, 1)
    az = np.arctan2(d[:, 1], d[:, 0])
    assert stats.kstest(az, "uniform", args=(-np.pi, 2 * np.pi)).pvalue > 1e-3


def test_paper_sampler_magnitudes_are_half_normal(rng):
    dt, rv = sample_pose_changes(rng, 20000, 0.03, np.deg2rad(20), "paper")
    for x, D in ((dt, 0.03), (rv, np.deg2rad(20))):
        m = np.linalg.norm(x, axis=1)
        assert stats.kstest(m, "halfnorm", args=(0, D)).pvalue > 1e-3
        assert np.abs((x / m[:, None]).mean(axis=0)).max() < 0.02


def test_release_sampler_is_truncated_and_uniform2017_is_per_axis(rng):
    D = 0.03
    dt, rv = sample_pose_changes(rng, 20000, D, 0.3, "release")
    m = np.linalg.norm(dt, axis=1)
    assert m.max() <= D + 1e-12
    # N(0, D/2) truncated at 2 sigma: |m| follows the half-normal conditioned on |m| <= D
    assert stats.kstest(m, stats.truncnorm(0, 2, scale=D / 2).cdf).pvalue > 1e-3
    dt, rv = sample_pose_changes(rng, 20000, D, np.deg2rad(10), "uniform2017")
    assert np.abs(dt).max() <= D and abs(dt.var() - D ** 2 / 3) < 0.05 * D ** 2 / 3
    assert stats.kstest(dt[:, 0], "uniform", args=(-D, 2 * D)).pvalue > 1e-3
    with pytest.raises(ValueError, match="sampler"):
        sample_pose_changes(rng, 3, D, 0.1, "nope")


def test_pose_change_round_trip_and_labels(rng):
    T = np.stack([make_pose(R, rng.normal(0, 1, 3)) for R in random_rotations(50, rng)])
    dt, rv = sample_pose_changes(rng, 50, 0.03, 0.3)
    T2 = apply_pose_change(T, dt, rv)
    dt2, rv2 = pose_change_between(T, T2)
    assert np.allclose(dt2, dt) and np.allclose(rv2, rv)
    # the rotation is about the object's origin: the origin moves by dt exactly
    assert np.allclose(T2[:, :3, 3] - T[:, :3, 3], dt)
    y = encode_labels(dt, rv, 0.03, 0.3)
    back_t, back_r = decode_labels(y, 0.03, 0.3)
    assert np.allclose(back_t, dt, atol=1e-7) and np.allclose(back_r, rv, atol=1e-6)


def test_sphere_poses_look_at_the_object(rng):
    T = sphere_poses(rng, 200, (0.4, 1.5))
    t = T[:, :3, 3]
    assert np.allclose(t[:, :2], 0, atol=1e-9)                     # the origin on the optical axis
    assert (t[:, 2] >= 0.4 - 1e-9).all() and (t[:, 2] <= 1.5 + 1e-9).all()


def sphere_key(renderer, radius=0.05):
    m = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    m.visual = trimesh.visual.ColorVisuals(m, vertex_colors=np.tile([200, 100, 50, 255], (len(m.vertices), 1)))
    renderer.add_mesh("test_sphere", m)
    return "test_sphere"


def test_tiles_match_direct_renders_and_crops_are_centred(rng):
    from sixdof.render import get_renderer

    r = get_renderer()
    key = sphere_key(r)
    T = np.stack([make_pose(R, [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.4, 1.0)])
                  for R in random_rotations(20, rng)])
    T[5, :3, 3] = [0.0, 0.0, 0.12]  # very near: projects beyond its crop, drawn alone
    crops = crop_windows(T, 0.1, 0.1, SYNTH_CAMERA, 32)
    alb, dep, msk = r.render_tiles(key, T, crops)
    assert r.tile_stats["tiles"] == 20
    for i in range(20):
        ref = r.render([(key, T[i])], crops[i])
        assert np.array_equal(ref.mask > 0, msk[i])
        both = msk[i]
        assert np.abs(ref.depth[both] - dep[i][both]).max() < 1e-4  # 0.1 mm
        if i != 5:
            vv, uu = np.nonzero(msk[i])                             # a sphere on the crop's centre
            assert abs(vv.mean() - 15.5) < 0.5 and abs(uu.mean() - 15.5) < 0.5
    import cv2

    near = np.stack([cv2.dilate(m.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0 for m in msk])
    assert (alb[msk] > 0).all() and (alb[~near] == 0).all()        # colour only on (and at the rim of) the object


def test_crop_image_samples_the_rays_of_the_cropped_intrinsics():
    intr = Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    u, v = np.meshgrid(np.arange(640), np.arange(480))
    img = np.stack([u, v], -1)
    win = object_crop_window([0.05, -0.02, 0.8], 0.2, 0.0, intr)
    crop = intr.cropped(*win, 50)
    out = crop_image(img, win, 50)
    # output pixel (i, j) comes from the full-image pixel its centre ray hits
    j, i = 17, 33
    x = (j - crop.cx) / crop.fx
    y = (i - crop.cy) / crop.fy
    assert tuple(out[i, j]) == (int(np.floor(intr.fx * x + intr.cx + 0.5)), int(np.floor(intr.fy * y + intr.cy + 0.5)))
    edge = crop_image(img, (-10.0, -10.0, 20.0), 20, fill=-1)
    assert (edge[:10, :10] == -1).all() and (edge[10:, 10:] >= 0).all()


def test_shading_known_answer():
    """pyrender's dielectric at the centre of a wall facing the camera, lit along the view axis:
    n = v = l = h, F = f0 = 0.04, G = 1, D = 1 / (pi a^2) with a = r^2 (r = 0.8)."""
    intr = Intrinsics(100.0, 100.0, 15.5, 15.5, 32, 32)
    depth = np.full((32, 32), 0.5, np.float32)                     # a wall facing the camera
    albedo = np.full((32, 32, 3), 100, np.uint8)
    a2 = 0.8 ** 4
    spec = 0.04 * (1 / (np.pi * a2)) / (4 + 0.001)
    diffuse = 0.96 * 0.96 / np.pi
    lin = ((100 / 255 + 0.055) / 1.055) ** 2.4                     # the sRGB texture decoded
    textured = 255 * (0.2 * lin + 2.0 * (diffuse * lin + spec)) ** (1 / 2.2)
    vertex = 255 * (100 / 255 * (0.2 + 2.0 * (diffuse + spec))) ** (1 / 2.2)
    out = shade(albedo, depth, intr, direction_cam=(0, 0, 1), intensity=2.0, ambient=0.2)
    assert np.abs(out[12:20, 12:20].astype(float) - textured).max() <= 1.0
    out_v = shade(albedo, depth, intr, direction_cam=(0, 0, 1), intensity=2.0, ambient=0.2, srgb=False)
    assert np.abs(out_v[12:20, 12:20].astype(float) - vertex).max() <= 1.0
    side = shade(albedo, depth, intr, direction_cam=(1, 0, 0), intensity=2.0, ambient=0.2)  # grazing: ambient only
    assert np.abs(side[8:24, 8:24].astype(float) - 255 * (0.2 * lin) ** (1 / 2.2)).max() <= 1.0
    # a batch with per-image intrinsics and lights equals image-by-image shading
    tilted = depth + np.linspace(0, 0.05, 32, dtype=np.float32)[None, :]
    other = Intrinsics(80.0, 90.0, 14.0, 17.0, 32, 32)
    batch = shade(np.stack([albedo, albedo]), np.stack([depth, tilted]), [intr, other],
                  direction_cam=np.array([[0, 0, 1.0], [0.3, 0.2, 1.0]]), intensity=np.array([2.0, 3.0]),
                  ambient=np.array([0.2, 0.4]), color=np.array([[1, 1, 1.0], [1, 0.9, 0.8]]))
    one = shade(albedo, tilted, other, direction_cam=(0.3, 0.2, 1.0), intensity=3.0, ambient=0.4, color=(1, 0.9, 0.8))
    assert np.array_equal(batch[0], out) and np.array_equal(batch[1], one)


def _shade_float64(albedo, n, view, light_dir, intensity, ambient, colour, srgb):
    """The docstring's model of :func:`shade`, written out per pixel in float64 (a reference)."""
    from sixdof.render import MATERIAL_ROUGHNESS as r

    l = -np.asarray(light_dir, float) / np.linalg.norm(light_dir)
    h = (l + view) / np.linalg.norm(l + view)
    nl, nv = np.clip(n @ l, 0.001, 1), np.clip(abs(n @ view), 0.001, 1)
    nh, vh = np.clip(n @ h, 0, 1), np.clip(view @ h, 0, 1)
    F = 0.04 + 0.96 * (1 - vh) ** 5
    k = (r + 1) ** 2 / 8
    G = nv / (nv * (1 - k) + k) * nl / (nl * (1 - k) + k)
    a2 = r ** 4
    D = a2 / (np.pi * (nh ** 2 * (a2 - 1) + 1) ** 2)
    spec = F * G * D / (4 * nl * nv + 0.001)
    x = albedo / 255.0
    rad = intensity * nl * np.asarray(colour, float)
    if srgb:
        b = np.where(x < 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)
        c = ambient * b + rad * ((1 - F) * 0.96 / np.pi * b + spec)
    else:
        c = x * (ambient + rad * ((1 - F) * 0.96 / np.pi + spec))
    return np.minimum(np.maximum(c, 0) ** (1 / 2.2), 1) * 255


@pytest.mark.parametrize("srgb", [True, False])
def test_shading_of_tilted_planes_against_a_float64_reference(rng, srgb):
    """Planes of known normal, seen through per-image crops and lit per image: every surface pixel
    of the batch within one 8-bit level of the model evaluated pixel by pixel in float64 with the
    plane's own normal (away from the image border, where the normals are one-sided)."""
    S, N = 24, 3
    crops = [Intrinsics(18.0 + 4 * i, 20.0 + 3 * i, 11.5 + i, 12.0 - i, S, S) for i in range(N)]   # wide: rays up to 35 deg
    normals = [np.array([0.0, 0.0, -1.0]), np.array([0.8, 0.0, -1.0]), np.array([-0.2, 0.5, -1.0])]
    depth = np.zeros((N, S, S), np.float32)
    for i, (c, nrm) in enumerate(zip(crops, normals)):   # the plane n . X = n . (0, 0, 0.6)
        u, v = np.meshgrid(np.arange(S), np.arange(S))
        ray = np.stack([(u - c.cx) / c.fx, (v - c.cy) / c.fy, np.ones((S, S))], -1)
        depth[i] = (nrm @ np.array([0, 0, 0.6])) / (ray @ nrm)
    depth[2, :5, :] = 0.0                                  # a patch of background
    albedo = rng.integers(0, 256, (N, S, S, 3)).astype(np.uint8)
    L = {"direction_cam": np.array([[0, 0, 1.0], [0.3, 0.2, 1.0], [-0.5, 0.1, 0.8]]), "intensity": np.array([2.0, 3.0, 1.5]),
         "ambient": np.array([0.2, 0.4, 0.3]), "color": np.array([[1, 1, 1.0], [1, 0.9, 0.8], [0.9, 1, 0.95]])}
    out = shade(albedo, depth, crops, srgb=srgb, **L)
    sp = surface_pixels(depth, crops)
    assert np.array_equal(shade(albedo, depth, crops, srgb=srgb, surface=sp, **L), out)
    assert np.array_equal(depth_normals(depth, crops)[sp["fg"]], sp["normals"])
    assert (out[2, :5] == 0).all() and (out[depth > 0].sum(-1) > 0).any()
    for i, (c, nrm) in enumerate(zip(crops, normals)):
        nrm = nrm / np.linalg.norm(nrm)
        for vv in range(7, S - 2, 3):
            for uu in range(2, S - 2, 3):
                view = -np.array([(uu - c.cx) / c.fx, (vv - c.cy) / c.fy, 1.0])
                ref = _shade_float64(albedo[i, vv, uu].astype(float), nrm, view / np.linalg.norm(view),
                                     L["direction_cam"][i], L["intensity"][i], L["ambient"][i], L["color"][i], srgb)
                assert np.abs(out[i, vv, uu] - ref).max() <= 1.0, (i, vv, uu, out[i, vv, uu], ref)


@pytest.mark.parametrize("obj", ["dragon", "dog"])   # a textured mesh and a vertex-coloured one
def test_shading_matches_the_lit_renders_of_the_captures(obj, data_dir):
    """A different method: pyrender's own lit pass (what the simulated Kinect sees) against
    shade() on the unlit tiles, same light; only the normals differ (vertex against depth)."""
    from sixdof.meshes import load_mesh, mesh_info
    from sixdof.render import Light, get_renderer

    r = get_renderer()
    mesh = load_mesh(data_dir / f"objects/{obj}/model.ply")
    r.add_mesh(f"shade_{obj}", mesh)
    w = mesh_info(mesh)["width_m"]
    T = sphere_poses(np.random.default_rng(3), 6, (0.8, 0.9))
    crops = crop_windows(T, w, 0.1, SYNTH_CAMERA, 96)
    L = Light(direction_cam=(0.3, 0.8, 0.6), intensity=3.0, ambient=0.4)
    alb, dep, msk = r.render_tiles(f"shade_{obj}", T, crops)
    ours = shade(alb, dep, crops, direction_cam=L.direction_cam, intensity=L.intensity, ambient=L.ambient,
                 srgb=r.albedo_is_srgb(f"shade_{obj}"))
    for i in range(len(T)):
        lit = r.render_crop([(f"shade_{obj}", T[i])], SYNTH_CAMERA, object_crop_window(T[i, :3, 3], w, 0.1, SYNTH_CAMERA),
                            96, light=L)
        both = (lit.mask > 0) & msk[i]
        assert np.abs(lit.rgb[both].mean(0) - ours[i][both].mean(0)).max() < 6.0
        assert np.median(np.abs(lit.rgb[both].astype(float) - ours[i][both])) < 6.0


def test_crop_mesh_renders_as_the_full_mesh(data_dir):
    """The decimated copy drawn into training crops: same silhouette, depth and colour as the
    full (textured) mesh at the crop's resolution."""
    from sixdof.meshes import FACES_PER_CROP_PIXEL, crop_mesh, load_mesh, mesh_info
    from sixdof.render import get_renderer

    r = get_renderer()
    full = load_mesh(data_dir / "objects/dragon/model.ply")
    small = crop_mesh(full, 48)
    assert len(small.faces) <= FACES_PER_CROP_PIXEL * 48 ** 2 < len(full.faces)
    assert small.visual.kind == "vertex" and small.metadata["albedo_srgb"] and crop_mesh(full, 150) is full
    r.add_mesh("cm_full", full)
    r.add_mesh("cm_small", small)
    assert r.albedo_is_srgb("cm_full") and r.albedo_is_srgb("cm_small")
    T = sphere_poses(np.random.default_rng(4), 32, (0.4, 1.5))
    crops = crop_windows(T, mesh_info(full)["width_m"], 0.1, SYNTH_CAMERA, 48)
    a1, d1, m1 = r.render_tiles("cm_full", T, crops)
    a2, d2, m2 = r.render_tiles("cm_small", T, crops)
    both = m1 & m2
    assert both.sum() / (m1 | m2).sum() > 0.97
    assert np.median(np.abs(d1 - d2)[both]) < 0.5e-3
    assert np.abs(a1[m1].mean(0) - a2[m2].mean(0)).max() < 4.0


def test_kinect_holes_follow_the_measured_rates(rng):
    from sixdof.synth import FAR_M, KINECT_HOLES, kinect_holes

    S = 200
    mask = np.zeros((S, S), bool)
    mask[20:180, 20:180] = True
    rel = np.zeros((S, S), np.float32)
    cos = np.ones((S, S), np.float32)
    cos[:, 100:] = np.cos(np.deg2rad(85.0))                          # right half at grazing incidence
    out = kinect_holes(rng, rel, mask, cos)
    hole = out >= FAR_M
    assert not hole[~mask].any() and (rel == 0).all()                # only the object, a new array
    edge = mask & ~np.pad(np.ones((156, 156), bool), 22)             # within 2 px of the silhouette
    front, graze = mask & ~edge, mask & ~edge
    front[:, 100:], graze[:, :100] = False, False
    h = KINECT_HOLES
    expect = {"edge": h["edge"], "front": h["base"], "graze": h["base"] + h["grazing"] * 25 / 30}
    # single pixels at p/2 plus 2 x 2 blocks started at p/8: 1 - (1 - p/2)(1 - p/8)^4, about p
    for name, sel in (("edge", edge), ("front", front), ("graze", graze)):
        p = expect[name]
        assert hole[sel].mean() == pytest.approx(1 - (1 - p / 2) * (1 - p / 8) ** 4, abs=0.02), name
    assert kinect_holes(rng, rel, mask, cos, scale=0.0) is rel


def test_relative_depth_and_kinect_resolution():
    d = np.array([[0.0, 0.9], [1.0, 3.0]], np.float32)
    assert np.allclose(relative_depth(d, 1.0), [[0.5, -0.1], [0.0, 0.5]])
    crop = Intrinsics(730.912, 730.912, 31.5, 31.5, 64, 64)       # twice the Kinect's angular density
    z = np.arange(64 * 64, dtype=np.float32).reshape(64, 64)
    low = kinect_depth_resolution(z, crop, 365.456)
    assert len(np.unique(low)) == 32 * 32
    assert kinect_depth_resolution(z, crop.cropped(0, 0, 64, 16), 365.456) is not None


def test_channel_statistics_are_over_pixels(rng):
    chunks = [{"rgb_a": rng.integers(0, 255, (n, 8, 8, 3), dtype=np.uint8), "depth_a": rng.normal(0, 0.1, (n, 8, 8)).astype(np.float16),
               "rgb_b": rng.integers(0, 255, (n, 8, 8, 3), dtype=np.uint8), "depth_b": rng.normal(0, 0.2, (n, 8, 8)).astype(np.float16)}
              for n in (3, 7)]
    mean, std = stats_from_sums(channel_sums(chunks[0]) + channel_sums(chunks[1]))
    allc = {k: np.concatenate([c[k] for c in chunks]).astype(np.float64) for k in chunks[0]}
    ref = [allc["rgb_a"][..., c] for c in range(3)] + [allc["depth_a"]] + [allc["rgb_b"][..., c] for c in range(3)] + [allc["depth_b"]]
    assert np.allclose(mean, [x.mean() for x in ref]) and np.allclose(std, [x.std() for x in ref])
    # not the mean of per-image standard deviations
    per_image = np.mean([x.std() for x in allc["depth_b"]])
    assert abs(per_image - std[7]) > 1e-4


def test_pairs_store_is_independent_of_process_and_shard_count(tmp_path, data_dir):
    spec = PairSpec(crop_px=24)
    mesh = data_dir / "objects/lego/model.ply"
    a = synthesize(tmp_path / "one.zarr", "lego", mesh, 0.12, 40, spec, seed=3, processes=1, chunk_pairs=16, shard_chunks=1)
    b = synthesize(tmp_path / "two.zarr", "lego", mesh, 0.12, 40, spec, seed=3, processes=2, chunk_pairs=16, shard_chunks=2)
    ga, gb = open_pairs(tmp_path / "one.zarr"), open_pairs(tmp_path / "two.zarr")
    for name in ("rgb_a", "depth_b", "label", "dropout"):
        assert np.array_equal(ga[name][:], gb[name][:])
    assert a["mean"] == b["mean"] and a["n_pairs"] == 40
    # labels are the pose changes between the stored pose A and the pose the B image shows
    assert np.allclose(ga["label"][:, :3] * spec.dt_m, ga["delta"][:, :3], atol=1e-6)
    assert not list(tmp_path.glob(".*"))                           # no temporary leftovers


def test_bad_pair_stores_are_named(tmp_path):
    import zarr

    with pytest.raises(ValueError, match="not a readable zarr"):
        open_pairs(tmp_path / "missing.zarr")
    g = zarr.open_group(str(tmp_path / "other.zarr"), mode="w")
    g.attrs["format"] = "something-else"
    with pytest.raises(ValueError, match="other.zarr: format"):
        open_pairs(tmp_path / "other.zarr")
    with pytest.raises(ValueError, match="sampler"):
        PairSpec(sampler="gaussian")


def test_make_pairs_images(data_dir):
    from sixdof.meshes import load_mesh
    from sixdof.render import get_renderer

    r = get_renderer()
    r.add_mesh("test_lego", load_mesh(data_dir / "objects/lego/model.ply"))
    spec = PairSpec(crop_px=32, augment={**PairSpec().augment, "hand": 0.0, "background": 0.0, "dropout": 0.0})
    out = make_pairs(r, "test_lego", 0.12, spec, np.random.default_rng(0), 8)
    assert out["rgb_a"].shape == (8, 32, 32, 3) and out["depth_a"].dtype == np.float16
    # the object sits at the centre of crop A; depth relative to its origin, far elsewhere
    d = out["depth_a"].astype(np.float32)
    assert (np.abs(d[:, 14:18, 14:18]) < 0.1).mean() > 0.8 and (d[:, 0, :] == 0.5).mean() > 0.5


def test_backgrounds_from_a_folder_of_rgbd_frames(tmp_path, rng):
    import cv2

    from sixdof.synth import Backgrounds, backgrounds_from_folder

    with pytest.raises(ValueError, match="no <name>.png"):
        backgrounds_from_folder(tmp_path, tmp_path / "bg.npz")
    for i in range(2):
        cv2.imwrite(str(tmp_path / f"{i}.png"), rng.integers(0, 255, (90, 160, 3), dtype=np.uint8))
        cv2.imwrite(str(tmp_path / f"{i}d.png"), np.full((90, 160), 1500 + i, np.uint16))
    assert backgrounds_from_folder(tmp_path, tmp_path / "bg.npz", size=(80, 45))["frames"] == 2
    bg = Backgrounds.load(tmp_path / "bg.npz")
    rgb, d, valid = bg.sample(rng, 16)
    assert rgb.shape == (16, 16, 3) and valid.all() and np.allclose(d, 0.0)  # relative to its median
    cv2.imwrite(str(tmp_path / "2.png"), np.zeros((90, 160, 3), np.uint8))
    cv2.imwrite(str(tmp_path / "2d.png"), np.zeros((90, 160), np.uint8))  # 8-bit depth: wrong
    with pytest.raises(ValueError, match="2.png"):
        backgrounds_from_folder(tmp_path, tmp_path / "bg2.npz")
    assert not (tmp_path / "bg2.npz").exists()
    (tmp_path / "junk.npz").write_bytes(b"nope")
    with pytest.raises(ValueError, match="junk.npz"):
        Backgrounds.load(tmp_path / "junk.npz")


_TILES = r"""
import sys
import numpy as np, trimesh
from sixdof.render import get_renderer
from sixdof.geometry import make_pose
from sixdof.synth import SYNTH_CAMERA, crop_windows
from scipy.spatial.transform import Rotation

r = get_renderer(msaa=sys.argv[1] == "msaa", raster_threads=0)
m = trimesh.creation.box((0.08, 0.05, 0.03))
r.add_mesh("box", m)
rng = np.random.default_rng(3)
T = np.stack([make_pose(Rotation.random(random_state=i).as_matrix(),
                        [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.4, 1.0)]) for i in range(9)])
crops = crop_windows(T, 0.1, 0.1, SYNTH_CAMERA, 32)
alb, dep, msk = r.render_tiles("box", T, crops)                 # without MSAA one flat pass
none, dep_only, msk_only = r.render_tiles("box", T, crops, rgb=False)
assert none is None and np.array_equal(dep_only, dep) and np.array_equal(msk_only, msk)
for i in range(9):
    ref = r.render([("box", T[i])], crops[i])                   # depth from the segmentation pass
    assert np.array_equal(ref.mask > 0, msk[i]), i
    assert np.abs(ref.depth - dep[i]).max() < 1e-4, i
    _, d1, m1 = r.render_tiles("box", T[i:i + 1], crops[i:i + 1])   # a lone tile: no guard band
    assert np.array_equal(m1[0], msk[i]) and np.abs(d1[0] - dep[i]).max() < 1e-4, i
print("ok")
"""


@pytest.mark.parametrize("msaa", ["msaa", "no_msaa"])
def test_tiles_with_and_without_colour_match_the_depth_pass(msaa):
    """Tiles with colour, depth-only tiles and a lone tile drawn without its guard band give the
    depth and mask of :meth:`Renderer.render`'s segmentation pass, on the trackers' and pair
    generator's renderer (no MSAA: one flat pass) and on one with MSAA (the frames' renderer; a
    multisampled depth-only pass would read back one sample off the pixel's centre). In a
    subprocess: one renderer per process."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _TILES, msaa], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]


@pytest.mark.parametrize("fraction", [0.15, 0.45, 0.75])
def test_the_edge_occluder_covers_the_asked_share_of_the_object_in_front(fraction):
    S = 48
    rr, cc = np.mgrid[0:S, 0:S]
    mask = (rr - 24) ** 2 + (cc - 20) ** 2 < 14 ** 2                 # a disc of object pixels
    for seed in range(5):
        rng = np.random.default_rng(seed)
        rgb = np.full((S, S, 3), 100, np.uint8)
        before = np.where(mask, 0.02 * (cc - 20) / 14, 0.3).astype(np.float32)   # a slanted object, a wall behind
        depth = before.copy()
        assert edge_occluder(rng, rgb, depth, mask, fraction)
        board = depth != before
        assert abs(board[mask].mean() - fraction) < 0.03              # the asked share of the object
        assert (depth[board] >= -0.5).all() and (depth[board] < before[mask].min() - 0.019).all()   # in front of it all
        # one straight edge: the board is a half-plane, so it is convex (its hull holds no other pixel)
        hull = cv2.convexHull(np.argwhere(board)[:, ::-1].astype(np.int32))
        inside = np.zeros((S, S), np.uint8)
        cv2.fillConvexPoly(inside, hull, 1)
        assert (inside.astype(bool) & ~board).sum() <= 2 * S          # up to the hull's own edge pixels
        assert (rgb[~board] == 100).all()                             # nothing else touched


def test_the_edge_occluder_leaves_an_empty_object_and_a_zero_share_alone():
    rng = np.random.default_rng(0)
    rgb, depth = np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8), np.float32)
    assert not edge_occluder(rng, rgb, depth, np.zeros((8, 8), bool), 0.5)
    assert not edge_occluder(rng, rgb, depth, np.ones((8, 8), bool), 0.0)
    assert not rgb.any() and not depth.any()


def test_occlude_batch_is_deterministic_and_respects_its_probability():
    S, n = 32, 200
    mask = np.zeros((n, S, S), bool)
    mask[:, 8:24, 8:24] = True

    def batch():
        return {"rgb_b": np.full((n, S, S, 3), 7, np.uint8), "depth_b": np.zeros((n, S, S), np.float16), "mask_b": mask}

    b1, b2 = batch(), batch()
    k1 = occlude_batch(np.random.default_rng(3), b1, 0.25, 0.8)
    k2 = occlude_batch(np.random.default_rng(3), b2, 0.25, 0.8)
    assert k1 == k2 and (b1["rgb_b"] == b2["rgb_b"]).all() and (b1["depth_b"] == b2["depth_b"]).all()
    assert 30 <= k1 <= 70                                             # ~50 of 200
    touched = (b1["depth_b"] < 0).any(axis=(1, 2))
    assert touched.sum() <= k1 and b1["depth_b"].dtype == np.float16
    assert occlude_batch(np.random.default_rng(3), batch(), 0.0, 0.8) == 0


@pytest.fixture(scope="module")
def hand_bank(tmp_path_factory):
    from sixdof.render import get_renderer

    path = tmp_path_factory.mktemp("hands") / "hands.npz"
    info = hand_sprite_bank(path, 32, seed=4, renderer=get_renderer())
    assert info == {"sprites": 24, "lights": 4, "size_px": 32}
    return path


def test_the_hand_bank_round_trips_and_a_bad_file_is_named(hand_bank, tmp_path):
    bank = HandSprites.load(hand_bank)
    assert bank.rgb.shape == (24, 4, 32, 32, 3) and bank.rgb.dtype == np.uint8 and bank.size_px == 32
    assert bank.mask.any(axis=(1, 2)).all() and (bank.depth[~bank.mask] == 0).all()
    # relative to the palm: a hand and forearm spans a few centimetres either side of it
    assert 0.01 < np.abs(bank.depth[bank.mask]).max() < 0.3
    bank.save(tmp_path / "again.npz")
    back = HandSprites.load(tmp_path / "again.npz")
    assert all((getattr(back, k) == getattr(bank, k)).all() for k in ("rgb", "depth", "mask"))
    (tmp_path / "bad.npz").write_bytes(b"not a bank")
    with pytest.raises(ValueError, match=r"bad\.npz: not a hand-sprite bank"):
        HandSprites.load(tmp_path / "bad.npz")
    np.savez(tmp_path / "short.npz", rgb=bank.rgb[:3], depth=bank.depth, mask=bank.mask)
    with pytest.raises(ValueError, match=r"short\.npz: inconsistent hand-sprite bank"):
        HandSprites.load(tmp_path / "short.npz")


def test_hold_batch_puts_the_palm_where_asked_and_only_in_front(hand_bank):
    bank = HandSprites.load(hand_bank)
    S, n = 32, 300
    wall = np.full((n, S, S), 0.4, np.float16)                     # everything far behind the palm
    batch = {"rgb_b": np.full((n, S, S, 3), 7, np.uint8), "depth_b": wall.copy()}
    k = hold_batch(np.random.default_rng(0), batch, bank, 0.5, (0.05, 0.05))
    assert 110 <= k <= 190                                          # ~150 of 300
    d = batch["depth_b"].astype(np.float32)
    hand = d < 0.39
    assert batch["depth_b"].dtype == np.float16 and hand.any(axis=(1, 2)).sum() <= k
    assert ((batch["rgb_b"] != 7).any(axis=-1) <= hand).all()       # colour changes only where the hand is
    # palm 50 mm in front of the origin: the hand's pixels lie within its own extent of -0.05 m
    extent = np.abs(bank.depth[bank.mask]).max()
    assert (d[hand] >= -0.05 - extent - 1e-3).all() and (d[hand] <= -0.05 + extent + 1e-3).all()
    # a hand never lands behind what is there: in front of a surface at -0.2 m, a palm at 0-10 mm
    near = {"rgb_b": np.full((20, S, S, 3), 7, np.uint8), "depth_b": np.full((20, S, S), -0.2, np.float16)}
    hold_batch(np.random.default_rng(1), near, bank, 1.0, (0.0, 0.01))
    assert (near["depth_b"] <= np.float16(-0.2)).all()
    # deterministic for a seed; probability 0 touches nothing; the sprite size must match
    again = {"rgb_b": np.full((n, S, S, 3), 7, np.uint8), "depth_b": wall.copy()}
    assert hold_batch(np.random.default_rng(0), again, bank, 0.5, (0.05, 0.05)) == k and (again["depth_b"] == batch["depth_b"]).all()
    assert hold_batch(np.random.default_rng(0), {"rgb_b": batch["rgb_b"][:4].copy(), "depth_b": wall[:4].copy()}, bank, 0.0, (0, 0.1)) == 0
    with pytest.raises(ValueError, match="hand sprites of 32 px for 16 px"):
        hold_batch(np.random.default_rng(0), {"rgb_b": np.zeros((2, 16, 16, 3), np.uint8),
                                              "depth_b": np.zeros((2, 16, 16), np.float16)}, bank, 1.0, (0, 0.1))
