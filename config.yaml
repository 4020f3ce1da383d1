# Default configuration: a full reproduction on the embedded data, sized for 2 CPU cores.
# The paper's scale is config/paper.yaml. Every key is described in src/sixdof/schemas/config.schema.yaml.
seed: 0
objects_sheet: data/objects.tsv
objects:
  benchmark: [dragon, dog, lego]
  other: [ycb_003_cracker_box, ycb_006_mustard_bottle, ycb_025_mug, ycb_035_power_drill, ycb_077_rubiks_cube, lmo_ape]
objects_stage:
  surface_points: 2000
  preview_px: 256
capture:
  source: simulated
  scenarios: [stability, occlusion, interaction]
  pivot_corners: 4
simulate:
  # the colour camera at a third of the Kinect V2 resolution (fx = 1081.37 / 3); paper: 1920x1080
  color_size: [640, 360]
  fps: 30
  # the MX-T40 records up to 515 Hz at full frame; at 100 Hz the ground truth of the free-hard sequences
  # (600 deg/s) missed 0.3 deg at every fit (docs/capture.md, "The Vicon's rate")
  vicon_rate_hz: 200
  # shortened sequences: stability keeps 10 scored frames after the 20 skipped ones; an occlusion
  # sequence holds two reset windows (18 frames), an interaction one 45 frames
  durations_s: {stability: 1.0, occlusion: 0.6, interaction: 1.5, objcal: 0.3, depth_target: 0.2, checkerboard: 4.0, pivot: 4.0}
  depth_target_distances_m: [0.6, 0.9, 1.2, 1.5, 1.8]
  # the lab's furniture: meshes of the objects sheet standing on the table (not the tracked objects)
  clutter: [ycb_003_cracker_box, ycb_006_mustard_bottle, ycb_025_mug, ycb_035_power_drill, ycb_077_rubiks_cube, lmo_ape]
calibration:
  # a frame is invalid where the Vicon lost the object for over 20 ms: 4 frames at 200 Hz
  gt_max_gap_frames: 4
synth:
  # sized for 2 CPU cores: small crops, a few thousand pairs per object (the paper: 150 px, 200k)
  pairs_per_object: 3000
  crop_px: 48
  sampler: paper
  dt_mm: 30
  dr_deg: 20
  # one worker per job: a 2-thread job waits for both cores and would run last (the pairs do not
  # depend on the worker count)
  threads: 1
train:
  # the learned models start from the committed pretrained generic model (data/pretrained/generic,
  # made from config/pretrain.yaml: README "Pretrained model"); the generic row is that model
  init: pretrained
  architecture: garon2018
  width: 0.25
  # 3 epochs of at most 3000 pairs (cosine learning-rate decay), 3000 per benchmark object for the multi-object model: 9000
  # an epoch (the paper: 25 epochs, 200k pairs per object); the run's largest stage after the simulator, held to the
  # 30-minute budget
  epochs: 3
  batch_size: 64
  max_pairs_per_epoch: 3000
  # three quarters of the fine-tuning pairs get a hand holding the object (palm 0-120 mm in front of its origin):
  # the interaction captures' hands grip the object, where the pairs' hand sprites stand 50-500 mm
  # in front (docs/training_pairs.md, "The fine-tuning hands")
  finetune_hands: {probability: 0.75, palm_mm: [0, 120]}
  threads: 1
models:
  # Table 2 on one object, Dt and Dr one at a time (the paper: 11 objects, Dt 10-50 mm, Dr 15-35 degrees)
  sweep: {objects: [dragon], dt_mm: [10, 30], dr_deg: [15, 25]}
  # the 2017 baseline is fine-tuned as Ours are, from a pretrained model of its own network
  # (config/pretrain_garon2017.yaml: the others only); from random weights on this run's 8,100
  # samples it learnt no rotation and lost to Static in the first interaction bin
  garon2017: {pretrained: data/pretrained/garon2017}
evaluate:
  # every deep tracker keeps, of its estimate, the network's step, the half step and the step's
  # rotation alone (where its gain is significant), the pose whose render fits the observed depth
  # best, and no translation where half of the estimate is hidden (the authors: every step;
  # docs/tracking.md "The depth check")
  depth_check: {enabled: true, truncation_mm: 20}
  # one prediction per iteration, as the authors: with the depth check, averaging 4 poses about the
  # estimate (count 4, 5 mm, 5 deg: the jitter fix before it) bought no jitter and ran under 25 fps
  # even alone on an idle core (42.0 against 33.7 ms a frame; docs/tracking.md "The depth check")
  pose_samples: {count: 1}
  # the closed loop chooses 1..5 iterations per model (every Table 3 model chose the largest, 3,
  # when 3 was the cap); a frame stops iterating once the depth check keeps no step, so the
  # extra iterations cost time only while the estimate still moves
  max_iterations: 5
