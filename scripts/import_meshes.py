#!/usr/bin/env python
"""Maintainer tool: build data/objects/ and data/objects.tsv from the scanned-mesh candidates.

It was run once to create what is committed in data/; the project never reads ../shared at run
time. How the copies were made (recorded in data/ATTRIBUTION.md as well):
  * scaled to metres with the factor of recommended_sets.json; the two files of unknown units
    (dragon, skull) are scaled so that their largest extent equals the paper's object width;
  * recentred at the vertex centroid (the paper's convention);
  * meshes over --max-faces faces decimated by quadric simplification (vertex colours carried
    by nearest source vertex; UV-textured meshes are never decimated);
  * textures resized to at most --texture-px pixels and saved as JPEG (quality 90);
  * written as binary PLY with normals (and UVs + 'comment TextureFile texture.jpg').

    python scripts/import_meshes.py --candidates ../shared/meshes_candidates --out data
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sixdof import meshes
from sixdof.atomic import write_text

# the paper's object names for the 11 stand-ins (REFERENCE.md section 2) and their widths in mm
PAPER_IDS = {"watering_can": "wateringcan", "cookie_jar": "cookiejar"}
PAPER_WIDTH_MM = {"clock": 222, "cookiejar": 187, "dog": 187, "dragon": 207, "kinect": 287, "lego": 119,
                  "shoe": 314, "skull": 218, "turtle": 225, "walkman": 141, "wateringcan": 287}
UNKNOWN_UNITS = {"dragon", "skull"}
SYMMETRY = {"ycb_024_bowl": "continuous", "ycb_065j_cups": "continuous",
            "lmo_eggbox": "discrete", "lmo_glue": "discrete"}
SOURCES = {  # folder -> (source, licence), from meshes_candidates/SOURCES.md
    "ycb_google16k": ("YCB Object and Model Set, google_16k scan (via elpis-lab/ycb_dataset)",
                      "CC BY 4.0 (YCB; unverified upstream)"),
    "lmo_bop": ("BOP LM-O / LINEMOD model (via yufu-wang/6D_Pose)", "unverified upstream (BOP LM-O)"),
    "odedstein": ("odedstein/meshes", "see scale_note"),
    "genesis": ("Stanford dragon, decimated and textured (via Genesis-Embodied-AI/Genesis)",
                "Stanford 3D Scanning Repository terms (research use); repo Apache-2.0"),
    "contactdb_objsim": ("ContactDB household object (via vikashplus/object_sim)",
                         "Apache-2.0 repo; upstream unverified"),
}
ODEDSTEIN_LICENCE = {"skull": "CC BY 3.0 (YahooJAPAN, Thingiverse thing:182365)",
                     "boot": "CC BY 4.0 (Harrison work boot scan by inciprocal, Sketchfab)"}


def object_id(name: str, path: str) -> str:
    if path.startswith("ycb_google16k/"):
        return "ycb_" + name.replace("-", "")
    return name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--candidates", default="../shared/meshes_candidates")
    ap.add_argument("--out", default="data")
    ap.add_argument("--max-faces", type=int, default=20000)
    ap.add_argument("--texture-px", type=int, default=1024)
    args = ap.parse_args()
    cand, out = Path(args.candidates), Path(args.out)
    sets = json.loads((cand / "recommended_sets.json").read_text())
    rows, attrib = [], []
    for role, key in (("benchmark", "benchmark"), ("other", "other")):
        for name, entry in sets[key].items():
            oid = PAPER_IDS.get(name, name) if role == "benchmark" else object_id(name, entry["path"])
            src = cand / entry["path"]
            mesh = meshes.load_mesh(src, scale_to_m=entry["scale_to_m"])
            note = f"file x {entry['scale_to_m']:g} = metres"
            if oid in UNKNOWN_UNITS:
                width = mesh.extents.max()
                factor = PAPER_WIDTH_MM[oid] / 1000.0 / width
                mesh.apply_scale(factor)
                note = f"units unknown: scaled to the paper's {PAPER_WIDTH_MM[oid]} mm width"
            n_src = len(mesh.faces)
            mesh = meshes.decimate(mesh, args.max_faces)
            if len(mesh.faces) < n_src:
                note += f"; decimated {n_src} -> {len(mesh.faces)} faces"
            mesh.apply_translation(-mesh.vertices.mean(axis=0))
            meshes.write_normalised(mesh, out / "objects" / oid, texture_px=args.texture_px)
            folder = entry["path"].split("/")[0]
            source, licence = SOURCES[folder]
            if folder == "odedstein":
                sub = entry["path"].split("/")[1]
                source, licence = f"odedstein/meshes ({sub})", ODEDSTEIN_LICENCE[sub]
            rows.append([oid, f"objects/{oid}/model.ply", role, SYMMETRY.get(oid, "none"),
                         name if role == "benchmark" else "", source, licence, note])
            attrib.append(f"| `{oid}` | {entry['path']} | {source} | {licence} | {note} |")
            ext = np.round(mesh.extents * 1000).astype(int)
            print(f"{oid:28s} {role:9s} {len(mesh.faces):6d} faces  extents {ext} mm  {meshes.appearance(mesh)}")
    header = "id\tmesh\trole\tsymmetry\tstands_in_for\tsource\tlicence\tscale_note\n"
    write_text(out / "objects.tsv", header + "".join("\t".join(r) + "\n" for r in rows))
    write_text(out / "ATTRIBUTION.md", ATTRIBUTION_HEAD.format(max_faces=args.max_faces, px=args.texture_px)
               + "\n".join(attrib) + "\n")


ATTRIBUTION_HEAD = """# Object meshes: origin, licence, and how the copies were made

Every mesh in `data/objects/<id>/` is a normalised copy of a public scanned mesh. They were made
once with `scripts/import_meshes.py`:

- scaled to metres; the dragon and the skull, whose files carry no units, were scaled so that their
  largest extent equals the paper's width for that object;
- recentred at the vertex centroid (the paper's `obj` frame);
- decimated by quadric simplification when over {max_faces} faces (vertex colours follow the nearest
  source vertex; UV-textured meshes are never decimated);
- textures resized to at most {px} px and re-encoded as JPEG, quality 90;
- stored as binary PLY with normals, vertex colours or UVs (`comment TextureFile texture.jpg`).

The benchmark objects are stand-ins for the paper's 11 objects (column `stands_in_for` of
`objects.tsv`); the real objects of the paper are not public as meshes we may redistribute.

| id | source file | source | licence | scale / processing |
|---|---|---|---|---|
"""

if __name__ == "__main__":
    main()
