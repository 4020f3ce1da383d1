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
# packaging (marker removal and the zarr store: tens of seconds a sequence) goes to SLURM nine
# sequences to a job, one after the other on one CPU: 33 submissions instead of 297 at the paper's
# scale (ingest and ground truth are already one job per object); a local run ignores groups
groups:
  - package_sequence=package
group-components:
  - package=9
default-resources:
  mem_mb: 2000
  runtime: 30
  # slurm_partition: gpu
set-resources:
  train_model:
    # slurm_partition: gpu
    mem_mb: 16000
