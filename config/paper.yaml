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
  vicon_rate_hz: 100
  durations_s: {stability: 5.0, occlusion: 10.0, interaction: 20.0, objcal: 1.0, depth_target: 1.0, checkerboard: 20.0, pivot: 5.0}
  depth_target_distances_m: [0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0]
