#!/usr/bin/env bash
# The project's checks, after scripts/setup.sh: the test suite (the Snakemake linter, dry runs of
# the default and the paper-scale configuration, unit tests, the whole DAG on config/tiny.yaml,
# bad inputs) and, as root, the SLURM test. Each phase prints its duration.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"

t0=$(date +%s)
echo "== pytest (lint, dry runs at both scales, unit and workflow tests)"
python -m pytest -q --durations=15 tests
t1=$(date +%s)
echo "== pytest took $((t1 - t0)) s"
if [ "$(id -u)" = 0 ]; then
  echo "== SLURM test (single-node cluster on this machine)"
  bash scripts/test_slurm.sh
  echo "== SLURM test took $(($(date +%s) - t1)) s"
else
  echo "== SLURM test skipped: it needs root (it installs and starts slurmctld, slurmd, munge)"
fi
