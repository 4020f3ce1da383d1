$schema: "https://json-schema.org/draft/2020-12/schema"
title: camera.json of a sequence folder in the authors' release layout (docs/exchange.md)
type: object
required: [focalX, focalY, centerX, centerY, width, height]
properties:
  focalX: {type: number, minimum: 10, maximum: 20000, description: focal length, pixels}
  focalY: {type: number, minimum: 10, maximum: 20000, description: focal length, pixels}
  centerX: {type: number, minimum: -0.5, maximum: 8192, description: principal point, pixels}
  centerY: {type: number, minimum: -0.5, maximum: 8192, description: principal point, pixels}
  width: {type: integer, minimum: 16, maximum: 8192}
  height: {type: integer, minimum: 16, maximum: 8192}
  distortion:
    oneOf:
      - type: "null"
      - type: array
        minItems: 5
        maxItems: 5
        items: {type: number, minimum: -100, maximum: 100}
