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
