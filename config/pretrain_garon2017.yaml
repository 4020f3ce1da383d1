# The pretrained start of the Garon and Lalonde 2017 baseline: the 2017 network and sampler
# (models.garon2017: uniform2017, Dt 20 mm, Dr 10 degrees, width 1) on the "other" objects only
# (it never sees a benchmark object), trained once by the project's own rules. Given on top of
# config.yaml:
#   .venv/bin/snakemake --cores 2 --configfile config/pretrain_garon2017.yaml pretrain
# then copied into data/pretrained/garon2017 (README, "Pretrained model"), where
# models.garon2017.pretrained finds it. Trained from random weights on the run's 8,100 samples the
# 2017 network learns no rotation (held-out rx / ry / rz correlation -0.11 to 0.20); this start
# gives the baseline the budget the pretrained generic model gives the models of Ours.
synth:
  pairs_per_object: 20000
  threads: 2
train:
  init: scratch
  # 540k samples (5 epochs of the 108k training pairs, cosine decay): about 24 min of this
  # machine's 2 cores (about 385 samples/s)
  epochs: 5
  max_pairs_per_epoch: 120000
  threads: 2
models:
  specific: false
  multi: false
  generic: false
  loo: false
  sweep: {objects: []}
  garon2017: {enabled: false, generic: true}
evaluate:
  tan2015: {enabled: false}
