$schema: "https://json-schema.org/draft/2020-12/schema"
title: meta_data.json of a sequence folder in the authors' release layout (docs/exchange.md)
description: every field optional; unknown fields are kept out of the import but allowed
type: object
properties:
  object: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
  sequence: {type: string, pattern: "^[a-z][a-z0-9_]*$"}
  fps: {oneOf: [{type: "null"}, {type: number, minimum: 1, maximum: 1000}], description: frames per second}
  timestamps_s:
    type: array
    items: {type: number}
    description: capture time of each frame, seconds, strictly increasing
  invalid_frames:
    type: array
    items: {type: integer, minimum: 0}
    description: frames without ground truth
  pose_convention: {type: string}
