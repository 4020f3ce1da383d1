#!/usr/bin/env bash
# The project's checks: unit and integration tests, the Snakemake linter, and dry runs of the
# default and the paper-scale configuration, and (as root) the SLURM test. Run after scripts/setup.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"

echo "== snakemake --lint"
snakemake --lint
echo "== dry run: default config"
snakemake -n --quiet rules
echo "== dry run: config/paper.yaml"
snakemake -n --quiet rules --configfile config/paper.yaml
echo "== pytest"
python -m pytest -q tests
if [ "$(id -u)" = 0 ]; then
  echo "== SLURM test (single-node cluster on this machine)"
  bash scripts/test_slurm.sh
else
  echo "== SLURM test skipped: it needs root (it installs and starts slurmctld, slurmd, munge)"
fi
