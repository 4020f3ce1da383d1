# The pretrained generic model: the "other" objects only (it never sees a benchmark object),
# trained once at a larger budget by the project's own rules. Given on top of config.yaml:
#   .venv/bin/snakemake --cores 2 --configfile config/pretrain.yaml pretrain
# then copied into data/pretrained/generic (README, "Pretrained model"), where the default run's
# train.init: pretrained finds it. Everything not set here (crop, sampler, Dt/Dr, network width,
# augmentations) is config.yaml's: the fine-tuned models must share them.
synth:
  pairs_per_object: 40000
  threads: 2
train:
  init: scratch
  # 1.2M samples (6 epochs of 200k of the 216k training pairs, cosine decay): about 70 min of this
  # machine's 2 cores (about 300 samples/s), 140 times what one default-run model sees; the
  # diagnosis of issue 15 found out-of-plane rotation still unlearnt at 240k samples
  epochs: 6
  max_pairs_per_epoch: 200000
  threads: 2
models:
  specific: false
  multi: false
  loo: false
  sweep: {objects: []}
  garon2017: {enabled: false}
