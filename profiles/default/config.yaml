# The workflow profile: Snakemake reads it on every invocation run from this directory (local
# runs, --profile profiles/local and profiles/slurm alike; `--workflow-profile none` skips it).
#
# Snakemake's job-rate limiter (default 100 jobs / 1 s) makes every scheduling round that leaves a
# ready job waiting start a timer that runs another round one timespan later, which starts its
# own timer: on 2 cores with a wide DAG the rounds pile up (1,789 rounds for the 91 ingest jobs
# of the default run, against 211 with 10 s), each re-reading every ready job's inputs. A 10 s
# timespan keeps that to one round per 10 s per timer; 1000 jobs per 10 s never throttles a
# submission (profiles/slurm submits at most 200 at a time). Measured in README, "Set-up".
max-jobs-per-timespan: "1000/10s"
