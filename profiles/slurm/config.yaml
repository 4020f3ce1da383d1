# A SLURM cluster through snakemake-executor-plugin-slurm:
#   snakemake --profile profiles/slurm --configfile config/paper.yaml
# Every rule declares threads (-> --cpus-per-task), mem_mb, runtime (minutes) and, for training
# and deep tracking, gpu (-> --gpus); the local rules (Snakefile `localrules:`) run on the node
# that runs Snakemake. Set your partition below (or with --default-resources slurm_partition=...).
executor: slurm
jobs: 200
latency-wait: 60
rerun-incomplete: true
retries: 1
printshellcmds: true
# without slurmdbd (no sacct), poll with squeue
slurm-status-command: squeue
# a sequence's three short steps after the simulator (checking its logs, ground truth, marker
# removal and packaging: seconds each) go to SLURM as one job, run one after the other on one CPU;
# a local run ignores groups
groups:
  - ingest_session=sequence
  - ground_truth_sequence=sequence
  - package_sequence=sequence
group-components:
  - sequence=1
default-resources:
  mem_mb: 2000
  runtime: 30
  # slurm_partition: gpu
set-resources:
  train_model:
    # slurm_partition: gpu
    mem_mb: 16000
