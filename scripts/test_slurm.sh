#!/usr/bin/env bash
# The SLURM test: a single-node SLURM cluster on this machine (scripts/slurm_cluster.sh), the small
# config (config/tiny.yaml + config/slurm_test.yaml) run once locally and once through
# `--profile profiles/slurm` (snakemake-executor-plugin-slurm), and the scored tables of both
# compared byte for byte. Each Snakemake run is guarded by a timeout that sends SIGINT (the
# executor ignores TERM); the cluster is stopped daemon by daemon on exit. Needs root.
#   bash scripts/test_slurm.sh            (after scripts/setup.sh)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
WORK=${SLURM_TEST_WORK:-/tmp/sixdof-slurm-test}
CFG="config/tiny.yaml config/slurm_test.yaml"
export PATH="$ROOT/.venv/bin:$PATH"

rm -rf "$WORK"
for d in local slurm; do
  mkdir -p "$WORK/$d"
  for n in Snakefile rules workflow_scripts config config.yaml envs docs profiles; do
    cp -r "$ROOT/$n" "$WORK/$d/"
  done
  ln -s "$ROOT/data" "$WORK/$d/data"
done

trap 'bash "$ROOT/scripts/slurm_cluster.sh" stop' EXIT
bash "$ROOT/scripts/slurm_cluster.sh" start

# the local run fills the CPU the SLURM run leaves idle while it waits on the queue
t0=$(date +%s)
(cd "$WORK/local" && timeout -s INT -k 30 1200 snakemake --cores 1 --configfile $CFG > run.log 2>&1; echo $? > rc) &
local_pid=$!
(cd "$WORK/slurm" && timeout -s INT -k 30 1500 snakemake --profile profiles/slurm \
   --seconds-between-status-checks 5 --slurm-init-seconds-before-status-checks 5 --configfile $CFG > run.log 2>&1) \
  || { tail -60 "$WORK/slurm/run.log"; echo "test_slurm: the SLURM run failed"; exit 1; }
t1=$(date +%s)
wait $local_pid
[ "$(cat "$WORK/local/rc")" = 0 ] || { tail -40 "$WORK/local/run.log"; echo "test_slurm: the local run failed"; exit 1; }
t2=$(date +%s)

submitted=$(grep -c "Job .* has been submitted with SLURM jobid" "$WORK/slurm/run.log" || true)
[ "$submitted" -gt 0 ] || { echo "test_slurm: no job went through SLURM"; exit 1; }
# the batches: one SLURM job for an object's ingest and one for its ground truth, not one per session
for rule in ingest_object_sessions ground_truth_object; do
  grep -q "rule_${rule}/" "$WORK/slurm/run.log" || { echo "test_slurm: no $rule job went through SLURM"; exit 1; }
done
status=0
for f in table3.csv table3.md table2.csv; do
  if cmp -s "$WORK/local/results/tables/$f" "$WORK/slurm/results/tables/$f"; then
    echo "test_slurm: results/tables/$f identical"
  else
    echo "test_slurm: results/tables/$f differs between the local and the SLURM run"
    diff "$WORK/local/results/tables/$f" "$WORK/slurm/results/tables/$f" | head -20
    status=1
  fi
done
(cd "$WORK/slurm" && snakemake -n --configfile $CFG 2>&1 | grep -q "Nothing to be done") \
  || { echo "test_slurm: the SLURM run left work to do"; status=1; }
echo "test_slurm: SLURM run $((t1 - t0)) s, both done after $((t2 - t0)) s, $submitted jobs submitted to SLURM"
exit $status
