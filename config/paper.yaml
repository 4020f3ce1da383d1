# The paper's scale (Garon et al. 2018): 11 benchmark objects, 33 others for the multi-object and
# generic models. Meant for a GPU cluster (see README, "Cluster").
seed: 0
objects_sheet: data/objects.tsv
objects:
  benchmark: all
  other: all
objects_stage:
  surface_points: 5000
  preview_px: 256
capture:
  source: simulated
  scenarios: [stability, occlusion, interaction]
  pivot_corners: 4
simulate:
  color_size: [1920, 1080]
  fps: 30
  vicon_rate_hz: 200
  durations_s: {stability: 5.0, occlusion: 10.0, interaction: 20.0, objcal: 1.0, depth_target: 1.0, checkerboard: 20.0, pivot: 5.0}
  depth_target_distances_m: [0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0]
  clutter: [ycb_003_cracker_box, ycb_006_mustard_bottle, ycb_025_mug, ycb_035_power_drill, ycb_077_rubiks_cube, lmo_ape]
calibration:
  gt_max_gap_frames: 4
synth:
  pairs_per_object: 200000
  crop_px: 150
  sampler: paper
  dt_mm: 30
  dr_deg: 20
  threads: 8
train:
  architecture: garon2018
  width: 1.0
  epochs: 25
  batch_size: 128
  threads: 4
  gpus: 1
  init: scratch
models:
  sweep: {objects: benchmark, dt_mm: [10, 20, 30, 40, 50], dr_deg: [15, 20, 25, 30, 35]}
