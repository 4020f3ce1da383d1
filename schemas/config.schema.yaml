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
  capture:
    type: object
    additionalProperties: false
    default: {}
    properties:
      source:
        type: string
        default: simulated
        description: >-
          "simulated" runs the rig simulator (rule simulate_session); any other value is the path of
          a folder of real raw logs with the same layout (docs/raw_formats.md).
      scenarios:
        type: array
        items: {type: string, enum: [stability, occlusion, interaction]}
        uniqueItems: true
        default: [stability, occlusion, interaction]
        description: Which of the paper's scenarios are captured (all 27 sequences by default).
      pivot_corners:
        type: integer
        minimum: 3
        maximum: 4
        default: 4
        description: Checkerboard corners calibrated with the pivot probe.
  simulate:
    type: object
    additionalProperties: false
    default: {}
    properties:
      color_size:
        type: array
        items: {type: integer, minimum: 64}
        minItems: 2
        maxItems: 2
        default: [960, 540]
        description: Kinect colour resolution (width, height); the sensor's native one is 1920x1080.
      fps: {type: number, exclusiveMinimum: 0, default: 30, description: Kinect frame rate (Hz).}
      vicon_rate_hz: {type: number, exclusiveMinimum: 0, default: 100}
      markers_per_object: {type: integer, minimum: 3, default: 7}
      marker_diameter_mm: {type: number, exclusiveMinimum: 0, default: 3}
      turntable_deg_s: {type: number, default: 40, description: Turntable speed in the occlusion scenario.}
      depth_target_distances_m:
        type: array
        items: {type: number, minimum: 0.5, maximum: 4.5}
        minItems: 2
        default: [0.6, 0.9, 1.2, 1.5, 1.8]
      durations_s:
        type: object
        additionalProperties: false
        default: {}
        description: >-
          Recorded durations (s). stability, occlusion, interaction: per sequence; objcal and
          depth_target: per static placement; checkerboard and pivot: per session.
        properties:
          stability: {type: number, exclusiveMinimum: 0, default: 5.0}
          occlusion: {type: number, exclusiveMinimum: 0, default: 10.0}
          interaction: {type: number, exclusiveMinimum: 0, default: 20.0}
          objcal: {type: number, exclusiveMinimum: 0, default: 0.5}
          depth_target: {type: number, exclusiveMinimum: 0, default: 0.3}
          checkerboard: {type: number, exclusiveMinimum: 0, default: 10.0}
          pivot: {type: number, exclusiveMinimum: 0, default: 5.0}
      sensor:
        type: object
        default: {}
        description: Overrides of the sensor-model constants (sixdof.simulate.SENSOR_DEFAULTS).
        additionalProperties: {type: number}
  calibration:
    type: object
    additionalProperties: false
    default: {}
    properties:
      sync_search_s:
        type: number
        exclusiveMinimum: 0
        default: 0.5
        description: Half-width of the window searched for the Vicon-Kinect time offset (s).
      gt_max_gap_frames:
        type: integer
        minimum: 1
        default: 2
        description: A ground-truth frame is flagged invalid when its bracketing Vicon samples are more than this many Vicon frames apart.
      manual_adjustments_dir:
        type: string
        default: data/manual_adjustments
        description: Folder of optional per-object manual adjustments (<object>.yaml with rotation_deg, translation_mm).
      objcal_model_points:
        type: integer
        minimum: 500
        default: 3000
        description: Mesh surface samples used by the object-calibration ICP.
  package:
    type: object
    additionalProperties: false
    default: {}
    properties:
      marker_window_px:
        type: integer
        minimum: 2
        default: 10
        description: Side of the depth patch replaced around each visible marker (paper 10 x 10), depth-camera pixels.
      marker_noise_mm:
        type: number
        minimum: 0
        default: 1.0
        description: Gaussian noise added to the rendered depth that replaces a marker patch.
      visibility_tol_m:
        type: number
        exclusiveMinimum: 0
        default: 0.01
        description: A marker is visible when the median depth around it is within this of its depth (paper 1 cm).
      frames_per_shard:
        type: integer
        minimum: 1
        default: 16
        description: Frames per shard file of the packaged zarr sequences.
  exchange:
    type: object
    additionalProperties: false
    default: {}
    properties:
      release_dir:
        type: [string, "null"]
        default: null
        description: >-
          Folder of the authors' released sequences ({object}_{sequence}/ with {i}.png, {i}d.png,
          poses.npy, camera.json); rule import_release packages each into results/imported/.
