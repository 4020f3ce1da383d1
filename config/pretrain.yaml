# The pretrained generic model: the "other" objects only (it never sees a benchmark object),
# trained once at a large budget by the project's own rules. Given on top of config.yaml:
#   .venv/bin/snakemake --cores 2 --configfile config/pretrain.yaml pretrain
# then copied into data/pretrained/generic (README, "Pretrained model"), where the default run's
# train.init: pretrained finds it. Everything not set here (crop, sampler, Dt/Dr, network width,
# augmentations) is config.yaml's: the fine-tuned models must share them.
synth:
  pairs_per_object: 30000
  threads: 2
train:
  init: scratch
  epochs: 6
  max_pairs_per_epoch: null
  threads: 2
models:
  specific: false
  multi: false
  loo: false
  sweep: {objects: []}
  garon2017: {enabled: false}
