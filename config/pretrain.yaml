# The pretrained generic model: the "other" objects only (it never sees a benchmark object),
# trained once at a larger budget by the project's own rules. Given on top of config.yaml:
#   .venv/bin/snakemake --cores 2 --configfile config/pretrain.yaml pretrain
# then copied into data/pretrained/generic (README, "Pretrained model"), where the default run's
# train.init: pretrained finds it. Everything not set here (crop, sampler, Dt/Dr, network width,
# augmentations) is config.yaml's: the fine-tuned models must share them.
synth:
  pairs_per_object: 30000
  threads: 2
train:
  init: scratch
  # 240k samples (3 epochs of 80k of the 162k training pairs, cosine decay): about 20 min of this
  # machine's 2 cores (205 samples/s), 27 times what one default-run model sees
  epochs: 3
  max_pairs_per_epoch: 80000
  threads: 2
models:
  specific: false
  multi: false
  loo: false
  sweep: {objects: []}
  garon2017: {enabled: false}
