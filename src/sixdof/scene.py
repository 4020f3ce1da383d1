"""Meshes of the simulated capture lab: a textured room and table, turntable, occluder panel, a
hand and forearm (as capsules, also used for the Vicon's line of sight), marker spheres, the
checkerboard and the planar depth target. Clutter and the distractors of the occluded stability
sequences are the bundled "other" object meshes, placed by :mod:`sixdof.simulate`. All in metres,
each in its own local frame (documented per builder); textures are procedural (seeded)."""
from __future__ import annotations

import numpy as np
import trimesh
from PIL import Image

TABLE_TOP_Z_M = 0.75


def _colored(mesh: trimesh.Trimesh, rgb) -> trimesh.Trimesh:
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.tile(np.r_[rgb, 255], (len(mesh.vertices), 1)))
    return mesh


def _noise_texture(rng, size: int, base_rgb, amp: float, scales=(4, 16, 64)) -> np.ndarray:
    """(size, size, 3) uint8: ``base_rgb`` modulated by smooth value noise at several scales
    (octaves of bilinearly upsampled uniform noise), amplitude ``amp`` in 8-bit levels."""
    import cv2

    acc = np.zeros((size, size), np.float32)
    for k, sc in enumerate(scales):
        g = rng.random((sc, sc)).astype(np.float32) - 0.5
        acc += cv2.resize(g, (size, size), interpolation=cv2.INTER_CUBIC) / (k + 1)
    img = np.asarray(base_rgb, np.float32)[None, None] + amp * acc[..., None]
    return np.clip(img, 0, 255).astype(np.uint8)


def _textured_quad(corners, image: np.ndarray, repeat=(1.0, 1.0)) -> trimesh.Trimesh:
    """A quad ``corners`` (4, 3) (counter-clockwise seen from its front) textured with ``image``
    (row 0 at the edge corners[3] -> corners[2]) repeated ``repeat`` times along (u, v)."""
    v = np.asarray(corners, dtype=np.float64)
    uv = np.array([[0, 0], [repeat[0], 0], [repeat[0], repeat[1]], [0, repeat[1]]], dtype=np.float64)
    quad = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
    quad.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.fromarray(image))
    return quad


def _posters(rng, img: np.ndarray, n: int) -> np.ndarray:
    """Paint ``n`` posters (a coloured sheet with a picture block and lines of 'text') on a wall
    texture, in place; returns it."""
    H, W = img.shape[:2]
    for _ in range(n):
        w, h = int(rng.uniform(0.06, 0.14) * W), int(rng.uniform(0.1, 0.25) * H)
        x, y = int(rng.uniform(0.02, 0.98) * W - w / 2), int(rng.uniform(0.25, 0.6) * H)
        x = int(np.clip(x, 0, W - w - 1))
        img[y:y + h, x:x + w] = rng.integers(170, 250, 3)
        img[y + h // 10:y + h // 2, x + w // 8:x + w - w // 8] = rng.integers(20, 200, 3)
        for k in range(y + h // 2 + 4, y + h - 4, max(3, h // 14)):
            img[k:k + 2, x + w // 8:x + w - int(rng.uniform(0.1, 0.5) * w)] = 40
    return img


def room(seed: int = 7) -> list:
    """A 6 x 6 x 3 m lab seen from inside; frame = Vicon world (z up, floor at z = 0). Textured:
    painted walls with posters and a whiteboard, a tiled floor, every face towards the inside.
    A list of textured quads (one texture each: the renderer draws them as one body)."""
    rng = np.random.default_rng(seed)
    parts = []
    floor = _noise_texture(rng, 512, (118, 112, 104), 40)
    floor[::64] = floor[:, ::64] = (70, 66, 60)   # tile joints, 64 px = 0.5 m
    parts.append(_textured_quad([[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]], floor, (3, 3)))
    walls = (((-3, 3), (3, 3)), ((3, 3), (3, -3)), ((3, -3), (-3, -3)), ((-3, -3), (-3, 3)))
    for k, ((x0, y0), (x1, y1)) in enumerate(walls):
        tex = _noise_texture(rng, 1024, (200 - 8 * k, 198 - 3 * k, 188 + 4 * k), 22)
        tex[-40:] = (95, 90, 85)                   # skirting board along the floor
        _posters(rng, tex, 5)
        if k == 0:                                  # a whiteboard on the wall behind the table
            tex[380:620, 300:720] = (238, 240, 242)
            tex[376:380, 296:724] = tex[620:624, 296:724] = (120, 120, 125)
        quad = [[x0, y0, 0], [x1, y1, 0], [x1, y1, 3.0], [x0, y0, 3.0]]
        parts.append(_textured_quad(quad, tex[::-1].copy()))  # inward: seen from the room's centre
    return parts


def table(seed: int = 11) -> list:
    """A 1.4 x 0.9 m table with a wood-grain top; frame = world, centred at the origin, top at
    z = 0.75 m. A list of meshes (the textured top, the slab and legs)."""
    import cv2

    rng = np.random.default_rng(seed)
    grain = rng.random((8, 512)).astype(np.float32)
    grain = cv2.resize(grain, (1024, 512), interpolation=cv2.INTER_CUBIC)
    streak = np.sin(np.linspace(0, 60 * np.pi, 512))[:, None] * 0.35
    wood = np.array([150, 105, 70], np.float32) * (0.8 + 0.25 * grain[..., None] + 0.08 * streak[..., None])
    wood = np.clip(wood + rng.normal(0, 3, wood.shape), 0, 255).astype(np.uint8)
    h = TABLE_TOP_Z_M
    top = _textured_quad([[-0.7, -0.45, h], [0.7, -0.45, h], [0.7, 0.45, h], [-0.7, 0.45, h]], wood)
    slab = _colored(trimesh.creation.box((1.4, 0.9, 0.04)), (120, 84, 56))
    slab.apply_translation([0, 0, h - 0.0205])
    parts = [top, slab]
    for x in (-0.65, 0.65):
        for y in (-0.4, 0.4):
            leg = _colored(trimesh.creation.box((0.05, 0.05, h - 0.04)), (90, 70, 50))
            leg.apply_translation([x, y, (h - 0.04) / 2])
            parts.append(leg)
    return [top, trimesh.util.concatenate(parts[1:])]


TURNTABLE_RADIUS_M = 0.2


def turntable() -> trimesh.Trimesh:
    """A 20 cm radius (``TURNTABLE_RADIUS_M``), 3 cm high turntable; frame: origin at the centre
    of its top, z up. Radial stripes make its rotation visible."""
    disc = trimesh.creation.cylinder(radius=TURNTABLE_RADIUS_M, height=0.03, sections=48)
    disc.apply_translation([0, 0, -0.015])
    ang = np.arctan2(disc.vertices[:, 1], disc.vertices[:, 0])
    stripe = (np.floor(ang / (np.pi / 6)) % 2).astype(bool)
    cols = np.where(stripe[:, None], [60, 60, 70, 255], [170, 170, 175, 255])
    disc.visual = trimesh.visual.ColorVisuals(disc, vertex_colors=cols.astype(np.uint8))
    return disc


PANEL_SIZE_M = (0.6, 0.7)  # the occluder panel: width, height (m)


def panel(width_m: float = PANEL_SIZE_M[0], height_m: float = PANEL_SIZE_M[1], seed: int = 5) -> list:
    """The occluder: a 2 cm thick board with a painted, slightly mottled face towards the
    camera; frame: centre of the board, x along width, y along height, z along thickness (the
    face at z = -0.01 m faces -z)."""
    rng = np.random.default_rng(seed)
    body = _colored(trimesh.creation.box((width_m, height_m, 0.02)), (70, 90, 130))
    w, h = width_m / 2, height_m / 2
    tex = _noise_texture(rng, 256, (72, 92, 132), 30)
    face = _textured_quad([[-w, -h, -0.0101], [-w, h, -0.0101], [w, h, -0.0101], [w, -h, -0.0101]], tex)
    return [body, face]


# The hand, as capsules (start, end, radius) in the hand frame: origin at the palm centre,
# fingers along +x, the palm facing +z, the thumb towards -y, the forearm along -x. Fingers
# curl towards +z by ``curl`` (0 flat, 1 a closed grip around an object ~8 cm thick).
_SKIN = (205, 160, 130)
_SLEEVE = (70, 80, 120)


def hand_capsules(curl: float = 0.8, reach_m: float = 0.0) -> list:
    """``[(p0 (3,), p1 (3,), radius_m, part)]`` of a right hand and forearm (``part``: 'skin' or
    'sleeve'); ``reach_m`` lengthens the first phalanges (a hand gripping a larger object)."""
    caps = []
    for k, (y, length) in enumerate(((0.03, 0.095), (0.01, 0.105), (-0.01, 0.1), (-0.03, 0.085))):
        seg = np.array([0.45 + reach_m / length, 0.3, 0.25]) * length
        base = np.array([0.045, y, 0.0])
        ang = 0.0
        p = base
        for j, L in enumerate(seg):
            ang += curl * (0.55 if j == 0 else 0.75)
            q = p + L * np.array([np.cos(ang), 0.0, np.sin(ang)])
            caps.append((p, q, 0.0095 - 0.001 * j - 0.0008 * abs(k - 1.5), "skin"))
            p = q
    t0 = np.array([0.0, -0.045, -0.005])
    t1 = t0 + np.array([0.035, -0.02, 0.02])
    t2 = t1 + np.array([0.03, 0.0, 0.01 + 0.03 * curl])
    caps += [(t0, t1, 0.012, "skin"), (t1, t2, 0.010, "skin")]
    for y in (-0.025, -0.008, 0.008, 0.025):        # the palm: four capsules side by side
        caps.append((np.array([-0.04, y, -0.002]), np.array([0.04, y, 0.0]), 0.014, "skin"))
    caps.append((np.array([-0.06, 0.0, -0.01]), np.array([-0.12, 0.0, -0.02]), 0.028, "skin"))   # wrist
    caps.append((np.array([-0.12, 0.0, -0.02]), np.array([-0.36, 0.0, -0.05]), 0.038, "sleeve"))  # forearm
    return caps


def _capsule_between(p0, p1, radius_m: float, rgb, sections: int = 12) -> trimesh.Trimesh:
    d = np.asarray(p1, float) - np.asarray(p0, float)
    L = float(np.linalg.norm(d))
    c = _colored(trimesh.creation.capsule(height=max(L, 1e-4), radius=radius_m, count=[sections, sections]), rgb)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d / L)
    if np.linalg.norm(axis) > 1e-9:
        c.apply_transform(trimesh.transformations.rotation_matrix(np.arccos(np.clip(d[2] / L, -1, 1)), axis))
    elif d[2] < 0:
        c.apply_transform(trimesh.transformations.rotation_matrix(np.pi, [1, 0, 0]))
    c.apply_translation((np.asarray(p0) + np.asarray(p1)) / 2)
    return c


def hand(curl: float = 0.8, reach_m: float = 0.0) -> trimesh.Trimesh:
    """The mesh of :func:`hand_capsules`: skin-coloured hand, a sleeve over the forearm."""
    parts = [_capsule_between(p, q, r, _SKIN if part == "skin" else _SLEEVE)
             for p, q, r, part in hand_capsules(curl, reach_m)]
    return trimesh.util.concatenate(parts)


def capsule_spheres(capsules, spacing: float = 0.5) -> tuple:
    """Spheres covering capsules, for line-of-sight tests: ``(centres (S, 3), radii (S,))``
    placed every ``spacing`` radii along each axis (the union is within the capsule)."""
    cs, rs = [], []
    for p, q, r, _ in capsules:
        n = max(2, int(np.ceil(np.linalg.norm(np.asarray(q) - p) / (spacing * r))) + 1)
        for a in np.linspace(0, 1, n):
            cs.append((1 - a) * np.asarray(p) + a * np.asarray(q))
            rs.append(r)
    return np.array(cs), np.array(rs)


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
