"""The objects sheet (``data/objects.tsv``): one row per object, the only place objects are declared.

Columns: ``id`` (``[a-z][a-z0-9_]*``, used in paths and wildcards), ``mesh`` (path relative to the
sheet), ``role`` (``benchmark``: tracked and scored; ``other``: training only), ``symmetry``
(``none``, ``continuous`` or ``discrete``, of shape and appearance together), ``stands_in_for``
(the paper's object it replaces, or empty), ``source``, ``licence``, ``scale_note``.
Meshes listed here are already normalised (metres, origin at the vertex centroid).
"""
from __future__ import annotations

import io
import re
from pathlib import Path

import pandas as pd

from .formats import read_text

ID_PATTERN = r"^[a-z][a-z0-9_]{0,63}$"
ROLES = ("benchmark", "other")
SYMMETRIES = ("none", "continuous", "discrete")
COLUMNS = ("id", "mesh", "role", "symmetry", "stands_in_for", "source", "licence", "scale_note")


class ObjectsSheetError(ValueError):
    """A bad objects sheet; the message names the file and the row."""


def read_objects_sheet(path) -> pd.DataFrame:
    """Read and check the sheet; returns it indexed by ``id`` with ``mesh_path`` (the sheet folder joined with ``mesh``) added."""
    path = Path(path)
    text = read_text(path, ObjectsSheetError, "objects sheet")  # BOM and CRLF tolerant
    try:
        df = pd.read_csv(io.StringIO(text), sep="\t", dtype=str, keep_default_na=False, comment="#")
    except Exception as exc:
        raise ObjectsSheetError(f"{path}: cannot parse as TSV ({exc})") from None
    missing = [c for c in ("id", "mesh", "role") if c not in df.columns]
    if missing:
        raise ObjectsSheetError(f"{path}: missing column(s) {missing}; expected {list(COLUMNS)}")
    for col in COLUMNS:
        if col not in df.columns:
            df[col] = "none" if col == "symmetry" else ""
    for i, row in df.iterrows():
        where = f"{path}, row {i + 2} (id {row['id']!r})"
        if not re.match(ID_PATTERN, row["id"]):
            raise ObjectsSheetError(f"{where}: id must match {ID_PATTERN} (lower case, digits, '_')")
        if row["role"] not in ROLES:
            raise ObjectsSheetError(f"{where}: role must be one of {ROLES}, got {row['role']!r}")
        if row["symmetry"] not in SYMMETRIES:
            raise ObjectsSheetError(f"{where}: symmetry must be one of {SYMMETRIES}, got {row['symmetry']!r}")
        mesh = Path(row["mesh"])
        if mesh.is_absolute() or ".." in mesh.parts:
            raise ObjectsSheetError(f"{where}: mesh path must be relative and inside {path.parent}")
        if not (path.parent / mesh).is_file():
            raise ObjectsSheetError(f"{where}: mesh file {path.parent / mesh} not found")
    dup = df["id"][df["id"].duplicated()].tolist()
    if dup:
        raise ObjectsSheetError(f"{path}: duplicate object id(s) {dup}")
    df["mesh_path"] = [str(path.parent / m) for m in df["mesh"]]
    return df.set_index("id", drop=False)


def select_objects(sheet: pd.DataFrame, role: str, selection) -> list[str]:
    """Ids of ``role`` chosen by a config selection: ``"all"`` or a list of ids (order kept)."""
    ids = sheet.index[sheet["role"] == role].tolist()
    if selection == "all":
        return ids
    unknown = [i for i in selection if i not in ids]
    if unknown:
        raise ObjectsSheetError(f"config selects {role} object(s) {unknown} that the objects sheet "
                                f"does not list with role {role!r}")
    return list(selection)


def prepare_object(mesh_path, info_path, points_path, preview_path, object_id: str,
                   n_points: int = 2000, seed: int = 0, preview_px: int = 256) -> dict:
    """Derived data of one object for the later stages: ``model_info.json`` (diameter, extents in
    metres, as BOP's models_info), a uniform surface sample with normals (``.npz``: ``points_m``,
    ``normals``) and a preview PNG of six rendered views (to check appearance and scale by eye)."""
    import numpy as np

    from . import atomic, meshes
    from .camera import Intrinsics
    from .geometry import make_pose, pose_from_euler
    from .images import write_png

    mesh = meshes.load_mesh(mesh_path)
    info = {"id": object_id, "mesh": str(mesh_path), **meshes.mesh_info(mesh)}
    pts, nrm = meshes.sample_surface(mesh, n_points, seed=seed)
    with atomic.atomic_path(points_path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, points_m=pts.astype(np.float32), normals=nrm.astype(np.float32))

    from .render import get_renderer

    r = get_renderer()
    r.add_mesh(object_id, mesh)
    f = preview_px * 1.2
    intr = Intrinsics(f, f, (preview_px - 1) / 2, (preview_px - 1) / 2, preview_px, preview_px)
    dist = 1.5 * info["diameter_m"]  # the object spans about 1.2 / 1.5 of the view
    tiles = []
    for angles in ([0, 0, 0], [90, 0, 0], [180, 0, 0], [-90, 0, 0], [0, 90, 0], [0, -90, 0]):
        T = make_pose(pose_from_euler(angles, degrees=True)[:3, :3], [0.0, 0.0, dist])
        res = r.render([(object_id, T)], intr)
        tile = res.rgb.copy()
        tile[res.mask == 0] = 255
        tiles.append(tile)
    sheet = np.concatenate([np.concatenate(tiles[:3], axis=1), np.concatenate(tiles[3:], axis=1)], axis=0)
    write_png(preview_path, sheet)
    atomic.write_json(info_path, info)
    return info


def gather_models_info(info_paths, out_path) -> dict:
    """One ``models_info.json`` for all prepared objects, keyed by object id."""
    from . import atomic
    from .formats import read_json

    table = {}
    for p in info_paths:
        info = read_json(p)
        table[info["id"]] = info
    atomic.write_json(out_path, table)
    return table
