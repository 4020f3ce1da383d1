# Default configuration: a full reproduction on the embedded data, sized for 2 CPU cores.
# The paper's scale is config/paper.yaml. Every key is described in schemas/config.schema.yaml.
seed: 0
objects_sheet: data/objects.tsv
objects:
  benchmark: [dragon, dog, lego]
  other: [ycb_003_cracker_box, ycb_006_mustard_bottle, ycb_025_mug, ycb_035_power_drill, ycb_077_rubiks_cube, lmo_ape]
objects_stage:
  surface_points: 2000
  preview_px: 256
