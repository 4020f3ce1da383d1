$schema: "https://json-schema.org/draft/2020-12/schema"
title: session.json, the operator's description of one capture session (docs/raw_formats.md)
description: >
  The folder's name must equal `session`, and for the object sessions start with `object`; a
  sequence session's `sequence` must equal the rest of the folder name (checked by
  sixdof.capture.session_info, which also checks that scenario and params agree with the name).
type: object
required: [session, kind]
properties:
  session: {type: string, pattern: "^[a-z][a-z0-9_]*(-[a-z][a-z0-9_]*)?$", description: the folder's name}
  kind:
    enum: [pivot, checkerboard, depth_target, background, objcal, sequence]
    description: what was recorded (docs/raw_formats.md, "Session names and kinds")
  object: {type: string, pattern: "^[a-z][a-z0-9_]*$", description: id of the objects sheet}
  sequence: {type: string, pattern: "^[a-z][a-z0-9_]*$", description: one of the paper's sequence names}
  scenario: {enum: [stability, occlusion, interaction]}
  params: {type: object}
  vicon_rate_hz: {type: number, exclusiveMinimum: 0, maximum: 2000, description: Vicon capture rate, Hz (Vicon cameras run up to 2 kHz)}
  board:
    type: object
    required: [cols, rows, square_m, inner_corners]
    properties:
      cols: {type: integer, minimum: 3, maximum: 100}
      rows: {type: integer, minimum: 3, maximum: 100}
      square_m: {type: number, minimum: 0.005, maximum: 0.5, description: side of one printed square, metres}
      margin_m: {type: number, minimum: 0, maximum: 1}
      inner_corners:
        type: array
        items: {type: integer, minimum: 2, maximum: 99}
        minItems: 2
        maxItems: 2
  corner: {type: integer, minimum: 0}
  corner_index: {type: integer, minimum: 0, description: row-major index of the inner corner the probe pivots on}
  probe:
    type: object
    required: [length_m]
    properties:
      length_m: {type: number, minimum: 0.01, maximum: 1.0, description: probe tip to its marker centre, metres}
      marker_diameter_m: {type: number, exclusiveMinimum: 0, maximum: 0.05}
  target_markers_m:
    type: array
    minItems: 3
    items:
      type: array
      minItems: 3
      maxItems: 3
      items: {type: number, minimum: -2, maximum: 2}
    description: marker centres in the target frame (its face is z = 0), metres
allOf:
  - if: {required: [kind], properties: {kind: {const: sequence}}}
    then: {required: [object, sequence]}
  - if: {required: [kind], properties: {kind: {const: objcal}}}
    then: {required: [object]}
  - if: {required: [kind], properties: {kind: {const: pivot}}}
    then: {required: [board, corner_index, probe]}
  - if: {required: [kind], properties: {kind: {const: checkerboard}}}
    then: {required: [board]}
  - if: {required: [kind], properties: {kind: {const: depth_target}}}
    then: {required: [target_markers_m]}
