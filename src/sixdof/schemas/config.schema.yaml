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
    description: Path of the objects sheet (TSV, src/sixdof/schemas/objects.schema.yaml).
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
          "simulated" runs the rig simulator (rules simulate_calibration_sessions and simulate_object_sessions); any other value is the path of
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
      vicon_rate_hz: {type: number, exclusiveMinimum: 0, default: 100, description: "Vicon frame rate (Hz); the MX-T40 records up to 515 Hz at full frame. The defaults of the marker dropouts are per 10 ms, whatever the rate."}
      markers_per_object: {type: integer, minimum: 3, default: 7}
      marker_diameter_mm: {type: number, exclusiveMinimum: 0, default: 3}
      turntable_deg_s: {type: number, default: 40, description: Turntable speed in the occlusion scenario.}
      turntable_offset_mm:
        type: array
        items: {type: number, minimum: 0}
        minItems: 2
        maxItems: 2
        default: [20, 40]
        description: >-
          Range (low, high) of the distance (mm) between the object's origin and the turntable's
          axis in the occlusion scenario: a hand does not put an object exactly on the axis, so it
          moves on a circle as the turntable turns (sixdof.simulate.turntable_offset). Its
          direction is random; it is shortened where the object's centre of mass would leave the
          turntable (the rest of the object may overhang the rim).
      clutter:
        type: array
        items: {type: string, pattern: "^[a-z][a-z0-9_]{0,63}$"}
        default: []
        description: >-
          Ids of the objects sheet whose meshes furnish the simulated lab (never a benchmark
          object): clutter on the table in every sequence and in the empty-rig backgrounds, and
          the distractor in front of the object in the occluded stability sequences. Its own list,
          apart from objects.other: adding an object for generic training does not change the
          recordings.
      clutter_objects:
        type: integer
        minimum: 0
        default: 4
        description: How many of the clutter meshes stand on the table in a session (drawn per session).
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
          depth_target: per static placement; background: per viewpoint of the empty rig (8
          viewpoints); checkerboard and pivot: per session.
        properties:
          stability: {type: number, exclusiveMinimum: 0, default: 5.0}
          occlusion: {type: number, exclusiveMinimum: 0, default: 10.0}
          interaction: {type: number, exclusiveMinimum: 0, default: 20.0}
          objcal: {type: number, exclusiveMinimum: 0, default: 0.5}
          depth_target: {type: number, exclusiveMinimum: 0, default: 0.3}
          checkerboard: {type: number, exclusiveMinimum: 0, default: 10.0}
          pivot: {type: number, exclusiveMinimum: 0, default: 5.0}
          background: {type: number, exclusiveMinimum: 0, default: 0.1, description: per viewpoint of the empty rig}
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
      gt_smooth_ms:
        type: number
        minimum: 0
        default: 140
        description: >-
          Half-window (ms) of the local polynomial fit (degree gt_smooth_order, each sample
          weighted by the markers the Vicon reconstructed in it) of the tracked body's Vicon
          trajectory where the ground truth (and marker removal) reads it at Kinect times; 140 ms
          is 29 samples at 100 Hz. 0 interpolates the raw Vicon samples. Used where gt_smooth_candidates is empty. At 100 Hz, median rotation error on
          the default free-hard sequences: 0.70 deg interpolated, 0.49 at 60 ms degree 2 (0.46
          weighted), 0.36 at 140 ms degree 4 weighted (0.39 unweighted; 160 ms: 0.44, degree 3 at
          100 ms: 0.67).
      gt_smooth_candidates:
        type: array
        items:
          type: array
          prefixItems: [{type: number, exclusiveMinimum: 0}, {type: integer, minimum: 1, maximum: 6}]
          minItems: 2
          maxItems: 2
        default: [[60, 2], [100, 2], [100, 4], [120, 4], [140, 4], [160, 4], [180, 6], [200, 6], [220, 6], [260, 6]]
        description: >-
          Candidate fits [half-window ms, degree] of the tracked body's Vicon trajectory; per
          sequence, the translation and the rotation each take the candidate whose fit best
          predicts the Vicon samples left out of it (leave-one-out cross-validation on the raw
          samples alone, sixdof.vicon.choose_smoothing). An empty list uses the fixed
          gt_smooth_ms and gt_smooth_order. On the default free-hard sequences at 200 Hz: median
          rotation error 0.29 deg chosen, 0.35 at the fixed 140 ms degree 4.
      gt_smooth_order:
        type: integer
        minimum: 1
        maximum: 6
        default: 4
        description: >-
          Degree of the local polynomial fit of gt_smooth_ms. A higher degree follows faster hand
          motion inside a wider window, which takes out more of the marker noise.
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
      marker_edge_px:
        type: integer
        minimum: 0
        default: 1
        description: Width of the band along the render's depth edges (silhouette, self-occlusion steps) where a marker patch takes the render only if the measurement agrees with it within 1 cm, and becomes a hole otherwise (0 = trust the render everywhere, as the paper). A time-of-flight sensor mixes two surfaces in the pixels next to a depth step.
      marker_footprint_px:
        type: number
        minimum: 0
        default: 1.25
        description: Reach (depth-camera pixels, either side of a pixel's ray) of the footprint test of marker removal, on a render 4 times finer over the markers' windows; a pixel whose footprint holds a depth step over 5 cm is treated like a band pixel of marker_edge_px. One pixel for the sensor's mixing neighbourhood plus a quarter for the ground truth's sub-pixel error; it finds the thin see-through gaps that one sample per pixel misses. 0 turns it off.
      depth_integration_ms:
        type: number
        minimum: 0
        default: 12
        description: Span of one depth frame's exposure (ms). Where the ground truth moves during it, marker removal treats the pixels swept by a moving edge (the object rendered at both ends) like edge pixels. 0 turns it off.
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
  synth:
    type: object
    additionalProperties: false
    default: {}
    description: Synthetic training pairs (sixdof.synth, docs/training_pairs.md).
    properties:
      pairs_per_object: {type: integer, minimum: 1, default: 200000, description: Pairs per object and sampling setting (paper 200k).}
      crop_px: {type: integer, minimum: 16, default: 150, description: Side of the network input crops (paper 150 px).}
      sampler: {type: string, enum: [paper, release, uniform2017], default: paper, description: "Pose-change sampler: the paper's N(0, D) magnitudes, the release's truncated N(0, D/2), or the 2017 uniform per-axis draws."}
      dt_mm: {type: integer, minimum: 1, default: 30, description: Translation scale Dt of the pose changes (mm).}
      dr_deg: {type: integer, minimum: 1, default: 20, description: Rotation scale Dr of the pose changes (degrees).}
      margin: {type: number, minimum: 0, default: 0.1, description: "Crop side = object width x (1 + margin)."}
      radius_m: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 2, maxItems: 2, default: [0.4, 1.5], description: Range of camera distances on the sphere around the object (m).}
      chunk_pairs: {type: integer, minimum: 1, maximum: 250, default: 64, description: Pairs per zarr chunk, rendered as one tile atlas.}
      shard_chunks: {type: integer, minimum: 1, default: 4, description: Chunks per zarr shard file; one worker job fills one shard.}
      threads: {type: integer, minimum: 1, default: 2, description: Worker processes of one synthesis job.}
      backgrounds:
        type: string
        default: simulated
        description: "'simulated': the rig's empty-scene frames (session calib_background of the capture source); else a folder of <name>.png / <name>d.png RGB-D frames."
      augment:
        type: object
        additionalProperties: false
        default: {}
        properties:
          background: {type: number, minimum: 0, maximum: 1, default: 1.0}
          hand: {type: number, minimum: 0, maximum: 1, default: 0.75}
          hsv: {type: number, minimum: 0, maximum: 1, default: 1.0}
          rgb_noise: {type: number, minimum: 0, default: 2.0}
          depth_noise_mm: {type: number, minimum: 0, default: 5.0}
          blur: {type: number, minimum: 0, maximum: 1, default: 0.3}
          kinect_depth: {type: number, minimum: 0, maximum: 1, default: 0.7}
          dropout: {type: number, minimum: 0, maximum: 1, default: 0.3}
          holes: {type: number, minimum: 0, default: 1.0, description: "Scale of the Kinect V2 hole model on the object (sixdof.synth.KINECT_HOLES, measured on the packaged sequences); 0 = no holes."}
          near_background: {type: number, minimum: 0, maximum: 1, default: 0.5, description: Probability that the background crop stands 0-100 mm behind the object with its depth range compressed (a supporting surface, sixdof.synth.NEAR_HI) rather than 100-500 mm.}
  train:
    type: object
    additionalProperties: false
    default: {}
    description: Training of the pose-change networks (sixdof.training).
    properties:
      architecture: {type: string, enum: [garon2018, garon2018_release], default: garon2018}
      width: {type: number, exclusiveMinimum: 0, default: 1.0, description: Channel width multiplier (paper 1.0).}
      epochs: {type: integer, minimum: 1, default: 25}
      batch_size: {type: integer, minimum: 2, default: 128}
      lr: {type: number, exclusiveMinimum: 0, default: 0.001}
      init:
        type: string
        enum: [scratch, pretrained]
        default: scratch
        description: >-
          'pretrained': the specific, multi-object, leave-one-out and Table 2 sweep models start from
          the weights in train.pretrained (fine-tuning), and the generic model is that pretrained model
          itself (it has seen no benchmark object; config/pretrain.yaml makes it); the Garon and
          Lalonde 2017 baseline, another network, is fine-tuned from models.garon2017.pretrained where
          that names a pretrained model of its network, else it starts from random weights. 'scratch':
          every model starts from random weights.
      finetune_lr: {type: number, exclusiveMinimum: 0, default: 0.001, description: "Peak learning rate of the models fine-tuned from the pretrained one (train.init pretrained). Chosen on held-out synthetic pairs: specific_dragon of the default run, one validation split, loss 0.117 / 0.102 / 0.093 / 0.100 at 1e-4 / 3e-4 / 1e-3 / 3e-3 (docs/training_pairs.md)."}
      finetune_occluder:
        type: object
        additionalProperties: false
        default: {}
        description: "The straight-edged occluder pasted on image B at fine-tuning time (sixdof.synth.occlude_batch): the pairs' hand sprites cover a median 11 % of the object and 3.5 % of pairs more than 45 %, where the occlusion scenario's panel covers 15-75 %. The pretrained generic model was made without it. Off by default: at probability 0.25 the default run's occlusion errors at 60-75 % halved for Ours specific, but the multi-object and leave-one-out models lost track under fast interaction motion, and so did Ours specific on dog with every board tried (docs/training_pairs.md)."
        properties:
          probability: {type: number, minimum: 0, maximum: 1, default: 0.0, description: Share of training pairs occluded (0 = off).}
          max_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.8, description: "Each occluded pair loses U(0, max_fraction) of its object's pixels."}
      finetune_hands:
        type: object
        additionalProperties: false
        default: {}
        description: "A holding hand pasted on image B at fine-tuning time (sixdof.synth.hold_batch, sprites from results/synth/hands.npz): its palm U(palm_mm) in front of the object's origin, where the synthesis's hand sprites stand 50-500 mm in front. In the interaction captures the hand holds the object: at the ground-truth pose 19-31 % of the object's pixels read 15 mm or more in front of it in the rotation kind (dragon, dog), and the models fine-tuned without these hands moved the estimate 7-12 mm towards the camera per network step there (dragon, dog). The pretrained generic model was made without them (docs/training_pairs.md)."
        properties:
          probability: {type: number, minimum: 0, maximum: 1, default: 0.0, description: Share of training pairs given a holding hand (0 = off).}
          palm_mm:
            type: array
            items: {type: number}
            minItems: 2
            maxItems: 2
            default: [0, 120]
            description: Range of the palm's distance in front of the object's origin (mm), drawn uniformly.
      occluder:
        type: object
        additionalProperties: false
        default: {}
        description: "The straight-edged occluder (as train.finetune_occluder, sixdof.synth.occlude_batch) of the models trained from random weights (train.init scratch: specific, multi-object, generic, leave-one-out; not the Table 2 sweep nor the 2017 baseline). Off by default, so config/paper.yaml keeps the paper's recipe. Measured for the pretrained generic model (config/pretrain.yaml with probability 0.25, max_fraction 0.8) and rejected: fine-tuned from it, Ours specific's occlusion error at 45-75 % halved in mm, but its stability jitter rose to 1.69 / 1.63 mm (far / occluded), the multi-object row fell behind the Static sanity row in the first interaction bin, and the generic row was 2.06x Ours specific at 15 % occlusion (docs/training_pairs.md, section Pretraining with the board)."
        properties:
          probability: {type: number, minimum: 0, maximum: 1, default: 0.0, description: Share of training pairs occluded (0 = off).}
          max_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.8, description: "Each occluded pair loses U(0, max_fraction) of its object's pixels."}
      hands:
        type: object
        additionalProperties: false
        default: {}
        description: "The holding hands (as train.finetune_hands) of the models trained from random weights (train.init scratch: specific, multi-object, generic, leave-one-out; not the Table 2 sweep nor the 2017 baseline). Off by default, so config/paper.yaml keeps the paper's recipe. Measured for the pretrained generic model (config/pretrain.yaml with probability 0.75, palm 0-120 mm) and rejected: fine-tuned from it, the default run's multi-object row fell behind the Static sanity row in the first interaction bin, Ours specific lost its lead over Static in free-hard failures, and the generic row was 2.4x Ours specific at 30 % occlusion (docs/training_pairs.md, section Pretraining with the holding hands)."
        properties:
          probability: {type: number, minimum: 0, maximum: 1, default: 0.0, description: Share of training pairs given a holding hand (0 = off).}
          palm_mm:
            type: array
            items: {type: number}
            minItems: 2
            maxItems: 2
            default: [0, 120]
            description: Range of the palm's distance in front of the object's origin (mm), drawn uniformly.
      pretrained: {type: string, default: data/pretrained/generic, description: "The pretrained generic model (a saved model folder) that train.init: pretrained starts from."}
      lr_schedule: {type: string, enum: [cosine, constant], default: cosine, description: "Learning rate per optimiser step: a 2 % linear warm-up then a cosine decay to 0 over all epochs, or constant (sixdof.training.learning_rate)."}
      weight_decay: {type: number, minimum: 0, default: 1.0e-6}
      val_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.1}
      max_pairs_per_epoch: {type: [integer, "null"], minimum: 1, default: null, description: "Cap on the pairs one epoch visits (a random subset each epoch); null = all. The multi-object model fine-tuned from the pretrained one (init: pretrained) trains on the benchmark objects only and its cap counts per object: this times the benchmark objects (sixdof.plan.model_plan)."}
      device: {type: string, enum: [auto, cpu, cuda], default: auto}
      threads: {type: integer, minimum: 1, default: 2, description: CPU threads of one training job.}
      gpus: {type: integer, minimum: 0, default: 0, description: "GPUs one training job asks the scheduler for (resources: gpu)."}
  models:
    type: object
    additionalProperties: false
    default: {}
    description: Which models to train (sixdof.training.model_plan).
    properties:
      specific: {type: boolean, default: true}
      multi: {type: boolean, default: true}
      generic: {type: boolean, default: true}
      loo: {type: boolean, default: true}
      sweep:
        type: object
        additionalProperties: false
        default: {}
        description: "Table 2: Dt and Dr varied one at a time (the other at its lowest value) for these objects."
        properties:
          objects:
            description: Objects of the sweep ("benchmark" for every benchmark object, or a list).
            oneOf:
              - {type: string, enum: [benchmark]}
              - {type: array, items: {type: string, pattern: "^[a-z][a-z0-9_]{0,63}$"}, uniqueItems: true}
            default: []
          dt_mm: {type: array, items: {type: integer, minimum: 1}, minItems: 1, default: [10, 20, 30, 40, 50]}
          dr_deg: {type: array, items: {type: integer, minimum: 1}, minItems: 1, default: [15, 20, 25, 30, 35]}
      garon2017:
        type: object
        additionalProperties: false
        default: {}
        description: The Garon & Lalonde 2017 baseline, one model per benchmark object.
        properties:
          enabled: {type: boolean, default: true}
          sampler: {type: string, enum: [paper, release, uniform2017], default: uniform2017}
          dt_mm: {type: integer, minimum: 1, default: 20}
          dr_deg: {type: integer, minimum: 1, default: 10}
          width: {type: number, exclusiveMinimum: 0, default: 1.0}
          lr: {type: number, exclusiveMinimum: 0, default: 0.005, description: "Learning rate of the models trained from random weights (a fine-tuned one takes train.finetune_lr)."}
          pretrained:
            type: [string, "null"]
            default: null
            description: "A pretrained model of the 2017 network (the others only, its sampler; made by config/pretrain_garon2017.yaml and copied to data/pretrained/garon2017, README). With train.init pretrained the garon2017_<o> models are fine-tuned from it as the specific models are (train.finetune_lr, the fine-tuning occluder and hands, the same epochs and cap); null: trained from random weights on the run's pairs, which on the default run's 8,100 samples learns no rotation (docs/tracking.md, \"A pretrained start for the 2017 baseline\")."
          generic:
            type: boolean
            default: false
            description: "Also train garon2017_generic, the 2017 network on the others only with its sampler: the pretrained start of models.garon2017.pretrained (config/pretrain_garon2017.yaml); not a tracker of the tables."
  evaluate:
    type: object
    additionalProperties: false
    default: {}
    description: Trackers on every sequence under the paper's protocols, scores and tables (sixdof.trackers, sixdof.protocols, sixdof.tracking, sixdof.tables, docs/tracking.md).
    properties:
      iterations:
        oneOf: [{type: integer, minimum: 1}, {const: auto}]
        default: auto
        description: "Network iterations per frame of the deep trackers: a number (the authors' test loop uses 3), or auto: per model and object, the count in 1..max_iterations with the lowest error of the tracker's closed loop on held-out synthetic pairs (rule closed_loop, sixdof.closed_loop)."
      max_iterations: {type: integer, minimum: 1, default: 3, description: "The largest iteration count that iterations: auto considers."}
      closed_loop_pairs: {type: integer, minimum: 1, default: 256, description: "Held-out pairs per model and object in the closed loop that chooses the iterations (iterations: auto)."}
      pose_samples:
        type: object
        additionalProperties: false
        default: {}
        description: >-
          The deep trackers' estimate per iteration from count poses about the current one
          (antithetic offsets of mm and deg, drawn once; sixdof.trackers.render_compare.DeepTracker):
          the mean of the count predicted poses. 1 is the authors' single prediction. The same for
          every deep tracker (Ours and Garon and Lalonde 2017), so that the tables compare networks.
        properties:
          count: {type: integer, minimum: 1, maximum: 64, default: 1, description: Poses per iteration (1 none).}
          mm: {type: number, minimum: 0, default: 3.0, description: "Translation offset scale, mm (sigma / sqrt 3 per axis)."}
          deg: {type: number, minimum: 0, default: 3.0, description: "Rotation offset scale, degrees (sigma / sqrt 3 per axis)."}
      depth_check:
        type: object
        additionalProperties: false
        default: {}
        description: >-
          The deep trackers' check of each iteration's step against the observed depth: of the
          estimate, the network's full step, the half step and the full step's rotation alone
          (the estimate's translation; kept only where its per-pixel gain is significant), keep
          the pose whose render fits the observed depth best (mean depth residual over the render's pixels, truncated at
          truncation_mm; sixdof.trackers.render_compare.DeepTracker, docs/tracking.md "The depth
          check"). Off by default, the authors' loop (config/paper.yaml); the same for every deep
          tracker of Table 3 (Ours and Garon and Lalonde 2017), so that the table compares
          networks; the Table 2 sweep runs without it unless table2.
        properties:
          enabled: {type: boolean, default: false}
          truncation_mm: {type: number, exclusiveMinimum: 0, default: 20, description: "Truncation of the per-pixel depth residual, mm: a pixel off by more, with no observed depth or behind an occluder counts this much."}
          table2: {type: boolean, default: false, description: "Also check the steps of the Table 2 trackers (the Dt / Dr sweep) and their closed loops. Off: Table 2 studies the network's training parameters, and with the check every sweep model's stability jitter was 0.00 and its occlusion rotation errors at 45-60 % about Static's (8.2-9.9 against 8.7 degrees), so that neither of the paper's two findings on Dt and Dr could be measured (the default run of 1e44cba)."}
      reset_every: {type: integer, minimum: 1, default: 15, description: Frames between resets to the ground truth (occlusion and interaction).}
      failure:
        type: object
        additionalProperties: false
        default: {}
        description: The free-hard failure rule.
        properties:
          t_mm: {type: number, exclusiveMinimum: 0, default: 30}
          r_deg: {type: number, exclusiveMinimum: 0, default: 20}
          frames: {type: integer, minimum: 1, default: 7, description: A failure is more than this many consecutive lost frames.}
      device: {type: string, enum: [auto, cpu, cuda], default: auto}
      threads: {type: integer, minimum: 1, default: 1, description: CPU threads of one tracking job.}
      gpus: {type: integer, minimum: 0, default: 0, description: "GPUs one deep-tracking job asks the scheduler for (resources: gpu)."}
      sanity: {type: boolean, default: true, description: Also run the ground-truth (scores zero) and static trackers.}
      icp:
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {type: boolean, default: true}
          crop_px: {type: integer, minimum: 16, default: 64, description: Side of the rendered crop the model points come from.}
          max_dist_mm: {type: number, exclusiveMinimum: 0, default: 20, description: Correspondence gate.}
          n_iter: {type: integer, minimum: 1, default: 10}
      tan2015:
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {type: boolean, default: true}
          grid: {type: integer, minimum: 2, default: 20, description: "Feature points per side of the crop lattice (the crop is the pair store's, synth.crop_px)."}
          iterations: {type: integer, minimum: 1, default: 2}
          sampler: {type: string, enum: [paper, release, uniform2017], default: uniform2017, description: "Pose-change sampler of the pair store the forest is fitted on (results/synth/<object>-<sampler>-dt<mm>-dr<deg>.zarr; the defaults name the Garon and Lalonde 2017 models' store)."}
          dt_mm: {type: integer, minimum: 1, default: 20, description: Translation scale of the training perturbations (Dt of the forest's pair store).}
          dr_deg: {type: integer, minimum: 1, default: 10, description: Rotation scale of the training perturbations (Dr of the forest's pair store).}
          n_train: {type: integer, minimum: 10, default: 3000, description: "Pairs of its store the forest is fitted on, per object (all of them where the store holds fewer, synth.pairs_per_object)."}
          n_trees: {type: integer, minimum: 1, default: 40}
      custom:
        type: object
        default: {}
        description: "Your trackers: name -> {class: 'package.module:Class', kwargs: {...}, label: ...}; each becomes a Table 3 row."
        propertyNames: {pattern: "^[a-z][a-z0-9_]{0,63}$"}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [class]
          properties:
            class: {type: string, pattern: "^[A-Za-z_][A-Za-z0-9_.]*:[A-Za-z_][A-Za-z0-9_]*$"}
            kwargs: {type: object, default: {}}
            label: {type: string}
      external:
        type: object
        default: {}
        description: "Predictions made elsewhere: name -> folder of <object>_<sequence>/prediction_pose.csv (the release layout); each becomes a Table 3 row."
        propertyNames: {pattern: "^[a-z][a-z0-9_]{0,63}$"}
        additionalProperties: {type: string}
