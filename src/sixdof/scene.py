"""Meshes of the simulated capture room: room, table, turntable, occluder panel, distractors, a
hand and arm, marker spheres, the checkerboard and the planar depth target. All in metres, each
in its own local frame (documented per builder)."""
from __future__ import annotations

import numpy as np
import trimesh
from PIL import Image

TABLE_TOP_Z_M = 0.75


def _colored(mesh: trimesh.Trimesh, rgb) -> trimesh.Trimesh:
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.tile(np.r_[rgb, 255], (len(mesh.vertices), 1)))
    return mesh


def room() -> trimesh.Trimesh:
    """A 6 x 6 x 3 m room seen from inside; frame = Vicon world (z up, floor at z = 0)."""
    parts = []
    floor = _colored(trimesh.creation.box((6.0, 6.0, 0.02)), (120, 110, 100))
    floor.apply_translation([0, 0, -0.01])
    parts.append(floor)
    for x, y, sx, sy, col in ((0, 3, 6, 0.02, (200, 200, 190)), (0, -3, 6, 0.02, (190, 195, 200)),
                              (3, 0, 0.02, 6, (205, 200, 185)), (-3, 0, 0.02, 6, (185, 190, 195))):
        wall = _colored(trimesh.creation.box((sx, sy, 3.0)), col)
        wall.apply_translation([x, y, 1.5])
        parts.append(wall)
    return trimesh.util.concatenate(parts)


def table() -> trimesh.Trimesh:
    """A 1.4 x 0.9 m table; frame = world, centred at the origin, top at z = 0.75 m."""
    top = _colored(trimesh.creation.box((1.4, 0.9, 0.04)), (150, 105, 70))
    top.apply_translation([0, 0, TABLE_TOP_Z_M - 0.02])
    parts = [top]
    for x in (-0.65, 0.65):
        for y in (-0.4, 0.4):
            leg = _colored(trimesh.creation.box((0.05, 0.05, TABLE_TOP_Z_M - 0.04)), (90, 70, 50))
            leg.apply_translation([x, y, (TABLE_TOP_Z_M - 0.04) / 2])
            parts.append(leg)
    return trimesh.util.concatenate(parts)


def turntable() -> trimesh.Trimesh:
    """A 20 cm radius, 3 cm high turntable; frame: origin at the centre of its top, z up. Radial
    stripes make its rotation visible."""
    disc = trimesh.creation.cylinder(radius=0.2, height=0.03, sections=48)
    disc.apply_translation([0, 0, -0.015])
    ang = np.arctan2(disc.vertices[:, 1], disc.vertices[:, 0])
    stripe = (np.floor(ang / (np.pi / 6)) % 2).astype(bool)
    cols = np.where(stripe[:, None], [60, 60, 70, 255], [170, 170, 175, 255])
    disc.visual = trimesh.visual.ColorVisuals(disc, vertex_colors=cols.astype(np.uint8))
    return disc


def panel(width_m: float = 0.6, height_m: float = 0.7) -> trimesh.Trimesh:
    """The occluder: a 2 cm thick board; frame: centre of the board, x along width, y along
    height, z along thickness."""
    return _colored(trimesh.creation.box((width_m, height_m, 0.02)), (70, 90, 130))


def distractor(kind: int) -> trimesh.Trimesh:
    """Distractor objects for the occluded stability sequences; frame: base centre, z up."""
    if kind % 2 == 0:
        m = _colored(trimesh.creation.box((0.08, 0.08, 0.22)), (180, 60, 50))
        m.apply_translation([0, 0, 0.11])
    else:
        m = _colored(trimesh.creation.cylinder(radius=0.045, height=0.18, sections=32), (60, 150, 80))
        m.apply_translation([0, 0, 0.09])
    return m


def hand() -> trimesh.Trimesh:
    """A hand and forearm in skin tone; frame: the palm centre, fingers along +x, the palm facing
    +z, the forearm along -x."""
    skin = (205, 160, 130)
    parts = [_colored(trimesh.creation.box((0.09, 0.085, 0.03)), skin)]
    for k, y in enumerate((-0.03, -0.01, 0.01, 0.03)):
        f = _colored(trimesh.creation.capsule(height=0.065 - 0.008 * abs(k - 1.5), radius=0.009), skin)
        f.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        f.apply_translation([0.08, y, 0.01])
        parts.append(f)
    thumb = _colored(trimesh.creation.capsule(height=0.05, radius=0.011), skin)
    thumb.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    thumb.apply_translation([0.02, -0.065, 0.015])
    parts.append(thumb)
    arm = _colored(trimesh.creation.cylinder(radius=0.035, height=0.3, sections=24), (90, 90, 140))  # sleeve
    arm.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    arm.apply_translation([-0.19, 0, 0])
    parts.append(arm)
    return trimesh.util.concatenate(parts)


def marker_spheres(centres_m, radius_m: float) -> trimesh.Trimesh:
    """Retro-reflective markers: light grey spheres at ``centres_m`` (in the frame of their body)."""
    parts = []
    for c in np.asarray(centres_m, dtype=np.float64):
        s = _colored(trimesh.creation.icosphere(subdivisions=1, radius=radius_m), (225, 225, 225))
        s.apply_translation(c)
        parts.append(s)
    return trimesh.util.concatenate(parts)


def checkerboard(cols: int, rows: int, square_m: float, margin_m: float, px_per_square: int = 40) -> trimesh.Trimesh:
    """A printed checkerboard of ``cols`` x ``rows`` squares on a white board, 5 mm thick.

    Frame ``pattern``: origin at the first inner corner, x along the columns, y along the rows,
    z into the board (the printed face is the plane z = 0 and faces -z). Inner corner (i, j)
    is at (i * square, j * square, 0), i < cols - 1, j < rows - 1: OpenCV's row-major order.
    """
    sq = px_per_square
    mpx = int(round(margin_m / square_m * sq))
    img = np.full((rows * sq + 2 * mpx, cols * sq + 2 * mpx, 3), 255, np.uint8)
    for r in range(rows):
        for c in range(cols):
            if (r + c) % 2 == 0:
                img[mpx + r * sq: mpx + (r + 1) * sq, mpx + c * sq: mpx + (c + 1) * sq] = 20
    w = cols * square_m + 2 * margin_m
    h = rows * square_m + 2 * margin_m
    x0, y0 = -square_m - margin_m, -square_m - margin_m  # board corner in the pattern frame
    v = np.array([[x0, y0, 0], [x0 + w, y0, 0], [x0 + w, y0 + h, 0], [x0, y0 + h, 0]], dtype=np.float64)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], dtype=np.float64)  # image row 0 is at y0
    front = trimesh.Trimesh(v, [[0, 2, 1], [0, 3, 2]], process=False)  # normal -z
    front.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.fromarray(img))
    back = _colored(trimesh.creation.box((w, h, 0.005)), (235, 235, 235))
    back.apply_translation([x0 + w / 2, y0 + h / 2, 0.0026])
    return front, back


def plane_target(size_m: float = 0.7) -> trimesh.Trimesh:
    """The planar target for depth correction: a matte board; frame: centre of its front face,
    which faces -z."""
    m = _colored(trimesh.creation.box((size_m, size_m, 0.01)), (215, 210, 200))
    m.apply_translation([0, 0, 0.005])
    return m


def marker_layout(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator, radius_m: float):
    """``n`` marker centres on the object's surface, preferably on flat regions, spread apart.

    Candidates are surface samples whose normal agrees with their neighbours' (flat); markers are
    picked by farthest-point sampling among them and lifted by their radius along the normal.
    Returns (centres (n, 3), surface points (n, 3), normals (n, 3)) in the object frame.
    """
    from scipy.spatial import cKDTree

    pts, fidx = trimesh.sample.sample_surface(mesh, 3000, seed=int(rng.integers(2**31)))
    nrm = mesh.face_normals[fidx]
    tree = cKDTree(pts)
    r = 0.01
    flat = np.zeros(len(pts))
    for i, nb in enumerate(tree.query_ball_point(pts, r)):
        flat[i] = np.mean(nrm[nb] @ nrm[i])
    cand = np.nonzero(flat > np.quantile(flat, 0.5))[0]
    chosen = [int(rng.choice(cand))]
    d = np.linalg.norm(pts[cand] - pts[chosen[0]], axis=1)
    for _ in range(n - 1):
        k = int(np.argmax(d))
        chosen.append(int(cand[k]))
        d = np.minimum(d, np.linalg.norm(pts[cand] - pts[cand[k]], axis=1))
    p, nn = pts[chosen], nrm[chosen]
    return p + radius_m * nn, p, nn
