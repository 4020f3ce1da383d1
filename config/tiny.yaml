# The smallest configuration that runs every rule; used by the integration tests.
seed: 0
objects_sheet: data/objects.tsv
objects:
  benchmark: [lego]
  other: [lmo_ape]
objects_stage:
  surface_points: 200
  preview_px: 64
capture:
  source: simulated
  scenarios: [stability, occlusion, interaction]
  pivot_corners: 4
simulate:
  color_size: [640, 360]
  durations_s: {stability: 0.8, occlusion: 0.2, interaction: 0.3, objcal: 0.1, depth_target: 0.1, checkerboard: 3.0, pivot: 4.0}
  depth_target_distances_m: [0.7, 1.4]
  clutter: [lmo_ape]
synth:
  pairs_per_object: 96
  crop_px: 32
  chunk_pairs: 32
  threads: 1
train:
  init: scratch
  width: 0.125
  epochs: 2
  batch_size: 16
  threads: 1
models:
  sweep: {objects: [lego], dt_mm: [10, 30], dr_deg: [15]}
evaluate:
  # a smaller forest for the Tan et al. tracker: its training dominated the tiny run's tracking
  tan2015: {n_train: 800, n_trees: 12}
  # as config.yaml: the deep trackers' steps are checked against the observed depth
  depth_check: {enabled: true}
