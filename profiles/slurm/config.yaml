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
# no groups: the short per-session steps are already one job per batch (the simulator, ingest and
# ground truth: the rig's calibration sessions, and each object's sessions). A group of packaging
# jobs would ask SLURM for the CPUs and memory of all its jobs at once (Snakemake sums the
# resources of a group's independent jobs), which a small node never grants
default-resources:
  mem_mb: 2000
  runtime: 30
  # slurm_partition: gpu
set-resources:
  train_model:
    # slurm_partition: gpu
    mem_mb: 16000
