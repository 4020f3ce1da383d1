# Overlay on config/tiny.yaml for the SLURM test (scripts/test_slurm.sh): fewer sequences and
# models, so that the queue's latency per DAG level stays affordable; every stage still runs.
capture:
  scenarios: [interaction]
models:
  multi: false
  generic: false
  loo: false
  sweep: {objects: []}
  garon2017: {enabled: false}
evaluate:
  tan2015: {enabled: false}
