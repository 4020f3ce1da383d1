$schema: "https://json-schema.org/draft/2020-12/schema"
title: kinect/calibration.json, the Kinect's factory calibration (docs/raw_formats.md)
description: >
  Bounds are physical: focal lengths of a real camera at these resolutions, a principal point
  inside the image, a depth-to-colour baseline under 0.25 m (a Kinect V2 has 52 mm: checked with
  the rigidity of T_depth_to_color by sixdof.kinect.read_calibration), a tick between 1 ns and
  10 ms (Kinect V2: 0.125 ms; the Windows SDK's RelativeTime: 100 ns).
type: object
required: [color, depth, T_depth_to_color]
$defs:
  intrinsics:
    type: object
    required: [fx, fy, cx, cy, width, height]
    properties:
      fx: {type: number, minimum: 10, maximum: 20000, description: focal length, pixels}
      fy: {type: number, minimum: 10, maximum: 20000, description: focal length, pixels}
      cx: {type: number, minimum: -0.5, maximum: 8192, description: principal point, pixels (inside the image)}
      cy: {type: number, minimum: -0.5, maximum: 8192, description: principal point, pixels (inside the image)}
      width: {type: integer, minimum: 16, maximum: 8192}
      height: {type: integer, minimum: 16, maximum: 8192}
      dist:
        type: array
        minItems: 5
        maxItems: 5
        items: {type: number, minimum: -100, maximum: 100}
        description: OpenCV (k1, k2, p1, p2, k3)
properties:
  color: {$ref: "#/$defs/intrinsics"}
  depth: {$ref: "#/$defs/intrinsics"}
  T_depth_to_color:
    type: array
    minItems: 4
    maxItems: 4
    items:
      type: array
      minItems: 4
      maxItems: 4
      items: {type: number, minimum: -1.0, maximum: 1.0}
    description: >
      depth camera -> colour camera, metres: every entry within [-1, 1] (rotation entries are, and
      a translation in millimetres is not); the rigidity and the baseline under 0.25 m are checked
      by sixdof.kinect.read_calibration
  depth_unit: {const: mm}
  timestamp_tick_s: {type: number, minimum: 1.0e-9, maximum: 0.01, description: seconds per timestamp tick}
