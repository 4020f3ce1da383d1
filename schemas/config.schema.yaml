$schema: "https://json-schema.org/draft/2020-12/schema"
description: Configuration of the 6-DOF tracker benchmark workflow (config.yaml, config/*.yaml).
type: object
additionalProperties: false
properties:
  seed:
    type: integer
    minimum: 0
    default: 0
    description: Master seed; every random stage derives its own seed from it.
  objects_sheet:
    type: string
    default: data/objects.tsv
    description: Path of the objects sheet (TSV, schemas/objects.schema.yaml).
  objects:
    type: object
    additionalProperties: false
    default: {}
    properties:
      benchmark:
        description: Benchmark objects to capture, track and score ("all" or a list of ids).
        oneOf:
          - {type: string, enum: [all]}
          - {type: array, items: {type: string, pattern: "^[a-z][a-z0-9_]{0,63}$"}, minItems: 1, uniqueItems: true}
        default: all
      other:
        description: Objects used for multi-object and generic training only ("all" or a list).
        oneOf:
          - {type: string, enum: [all]}
          - {type: array, items: {type: string, pattern: "^[a-z][a-z0-9_]{0,63}$"}, uniqueItems: true}
        default: all
  objects_stage:
    type: object
    additionalProperties: false
    default: {}
    properties:
      surface_points:
        type: integer
        minimum: 100
        default: 2000
        description: Points sampled uniformly on each mesh surface (metrics, ICP, marker placement).
      preview_px:
        type: integer
        minimum: 32
        maximum: 1024
        default: 256
        description: Side of one rendered view in the per-object preview sheet, pixels.
