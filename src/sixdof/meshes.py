"""Object meshes: loading (obj/ply/stl, textures or vertex colours), the paper's normalisation
(metres, origin at the vertex centroid), diameter and uniform surface samples.

The mesh frame ``obj`` of the paper has its origin at the centroid of the mesh *vertices*
(not the volume or surface centroid): :math:`o = \\frac1N \\sum_i v_i`.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image
from scipy.spatial import ConvexHull, QhullError, cKDTree
from scipy.spatial.distance import pdist

from . import atomic

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".gltf", ".off")


class MeshError(ValueError):
    """A mesh file that cannot be used; the message names the file."""


def _texture_image(material):
    """The base-colour image of a trimesh material (simple or PBR), or None."""
    if material is None:
        return None
    img = getattr(material, "image", None)
    if img is None:
        img = getattr(material, "baseColorTexture", None)
    return img


def load_mesh(path, scale_to_m: float = 1.0, recentre: bool = True) -> trimesh.Trimesh:
    """Load one mesh with its appearance, scaled to metres and (optionally) recentred.

    ``scale_to_m`` multiplies file coordinates to give metres (0.001 for a file in mm).
    After loading, ``mesh.metadata['source_centroid_m']`` holds the vertex centroid that was
    subtracted, so the source frame can be recovered.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"{path}: mesh file not found")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(f"{path}: unsupported mesh format {path.suffix!r} (use {', '.join(MESH_SUFFIXES)})")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for a broken file
        raise MeshError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0 or len(mesh.vertices) < 3:
        raise MeshError(f"{path}: no triangles in file")
    if not np.all(np.isfinite(mesh.vertices)):
        raise MeshError(f"{path}: non-finite vertex coordinates")
    if mesh.visual.kind not in ("texture", "vertex"):
        # geometry only (e.g. STL, one vertex per face corner): weld coincident vertices
        mesh.merge_vertices()
    mesh.apply_scale(float(scale_to_m))
    centroid = mesh.vertices.mean(axis=0)
    if recentre:
        mesh.apply_translation(-centroid)
    mesh.metadata["source_centroid_m"] = centroid.tolist()
    mesh.metadata["source_path"] = str(path)
    return mesh


def appearance(mesh: trimesh.Trimesh) -> str:
    """'texture', 'vertex_color' or 'none'."""
    if mesh.visual.kind == "texture" and _texture_image(mesh.visual.material) is not None:
        return "texture"
    if mesh.visual.kind == "vertex":
        return "vertex_color"
    return "none"


def diameter_m(vertices) -> float:
    """Largest distance between two vertices, :math:`\\max_{i,j} \\lVert v_i - v_j \\rVert` (metres).

    The farthest pair always lies on the convex hull, so pairs are searched among hull vertices.
    """
    v = np.asarray(vertices, dtype=np.float64)
    try:
        v = v[ConvexHull(v).vertices]
    except (QhullError, ValueError):
        pass  # flat or degenerate: fall back to all vertices
    if len(v) > 20000:
        raise MeshError(f"diameter: {len(v)} candidate vertices, too many for pairwise search")
    return float(pdist(v).max()) if len(v) > 1 else 0.0


def sample_surface(mesh: trimesh.Trimesh, n: int, seed: int = 0):
    """``n`` points uniform over the surface area (area-weighted triangle choice, then uniform
    barycentric coordinates) with their face normals. Returns ``(points (n, 3), normals (n, 3))``."""
    pts, face_idx = trimesh.sample.sample_surface(mesh, int(n), seed=seed)
    return np.asarray(pts), np.asarray(mesh.face_normals[face_idx])


def mesh_info(mesh: trimesh.Trimesh) -> dict:
    """Summary in metres, with the BOP ``models_info`` fields (min, size) and the paper's width."""
    lo, hi = mesh.bounds
    return {
        "diameter_m": diameter_m(mesh.vertices),
        "min_m": lo.tolist(),
        "size_m": (hi - lo).tolist(),
        "width_m": float((hi - lo).max()),
        "n_vertices": int(len(mesh.vertices)),
        "n_faces": int(len(mesh.faces)),
        "appearance": appearance(mesh),
        "centroid_m": mesh.vertices.mean(axis=0).tolist(),
    }


# ---------------------------------------------------------------- normalised copies in data/
def decimate(mesh: trimesh.Trimesh, max_faces: int) -> trimesh.Trimesh:
    """Quadric decimation to at most ``max_faces``; vertex colours follow the nearest source vertex.
    UV-textured meshes are not decimated (their seams would break)."""
    if len(mesh.faces) <= max_faces or mesh.visual.kind == "texture":
        return mesh
    import fast_simplification

    ratio = 1.0 - max_faces / len(mesh.faces)
    v, f = fast_simplification.simplify(mesh.vertices.astype(np.float32), mesh.faces.astype(np.int32), ratio)
    out = trimesh.Trimesh(vertices=v.astype(np.float64), faces=f, process=False)
    if mesh.visual.kind == "vertex":
        _, idx = cKDTree(mesh.vertices).query(out.vertices)
        out.visual = trimesh.visual.ColorVisuals(out, vertex_colors=mesh.visual.vertex_colors[idx])
    out.metadata.update(mesh.metadata)
    return out


# faces of a mesh drawn into crops of S x S pixels: at most this many per crop pixel (an object
# fills at most S^2 pixels; two faces per pixel keep the silhouette within a pixel)
FACES_PER_CROP_PIXEL = 2


def crop_mesh(mesh: trimesh.Trimesh, crop_px: int) -> trimesh.Trimesh:
    """The copy of an object's mesh that training pairs and render-and-compare trackers draw
    into ``crop_px`` crops: decimated (:func:`decimate`) to at most
    ``FACES_PER_CROP_PIXEL * crop_px**2`` faces when it has more. A UV-textured mesh is baked to
    vertex colours first (the texture sampled at each vertex, duplicate seam vertices merged) and
    keeps ``metadata["albedo_srgb"] = True``: its colours are still sRGB-encoded texture values
    (:meth:`sixdof.render.Renderer.albedo_is_srgb`). Both sides of a tracker's comparison
    (its training pairs and its renders) use this same copy."""
    max_faces = FACES_PER_CROP_PIXEL * int(crop_px) ** 2
    if len(mesh.faces) <= max_faces:
        return mesh
    out = mesh.copy()
    if out.visual.kind == "texture":
        out.visual = out.visual.to_color()
        out.metadata["albedo_srgb"] = True
    out.merge_vertices()
    return decimate(out, max_faces)


def write_normalised(mesh: trimesh.Trimesh, out_dir, texture_px: int = 1024, jpeg_quality: int = 90) -> Path:
    """Write ``model.ply`` (binary, metres, normals, vertex colours or UVs) and ``texture.jpg``
    (a texture resized to at most ``texture_px``) into ``out_dir``; atomic per file."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    header_extra = b""
    if appearance(mesh) == "texture":
        img = _texture_image(mesh.visual.material).convert("RGB")
        if max(img.size) > texture_px:
            img.thumbnail((texture_px, texture_px), Image.LANCZOS)
        buf = io.BytesIO()
        img.save(buf, format="JPEG", quality=jpeg_quality, optimize=True)
        atomic.write_bytes(out_dir / "texture.jpg", buf.getvalue())
        header_extra = b"comment TextureFile texture.jpg\n"
    data = trimesh.exchange.ply.export_ply(mesh, encoding="binary", vertex_normal=True)
    if header_extra:
        first_nl = data.index(b"\n", data.index(b"format")) + 1
        data = data[:first_nl] + header_extra + data[first_nl:]
    atomic.write_bytes(out_dir / "model.ply", data)
    return out_dir / "model.ply"
