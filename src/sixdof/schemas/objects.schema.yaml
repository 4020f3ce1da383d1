$schema: "https://json-schema.org/draft/2020-12/schema"
description: One row of the objects sheet (data/objects.tsv).
type: object
properties:
  id:
    type: string
    pattern: "^[a-z][a-z0-9_]{0,63}$"
    description: Object id, used in file paths and wildcards (lower case, digits, underscore).
  mesh:
    type: string
    pattern: "^[A-Za-z0-9_./-]+\\.(ply|obj|stl|glb|gltf|off)$"
    description: Mesh path relative to the sheet; metres, origin at the vertex centroid.
  role:
    type: string
    enum: [benchmark, other]
  symmetry:
    type: string
    enum: [none, continuous, discrete]
  stands_in_for:
    type: string
    description: The paper's object this mesh replaces, if any.
  source:
    type: string
  licence:
    type: string
  scale_note:
    type: string
required: [id, mesh, role, symmetry, source, licence]
