# The smallest configuration that runs every rule; used by the integration tests.
seed: 0
objects_sheet: data/objects.tsv
objects:
  benchmark: [lego]
  other: [lmo_ape]
objects_stage:
  surface_points: 200
  preview_px: 64
