#!/usr/bin/env bash
# A sweep as a Slurm job array: one shard per array task, then one merge.
# docs/studies.md explains the files; every shard writes its own directory,
# so tasks never share a file, and a task that is killed or preempted picks
# up where it stopped when it runs again (--resume).
#
# Submit (from the repository, after `cargo build --release -p skyrelay-cli`):
#   SWEEP=sweeps/coverage-radius.toml OUT=runs/radius sbatch --array=1-8 scripts/slurm-sweep.sh
# and, once every task has finished:
#   target/release/skyrelay sweep-merge runs/radius/shard-* --out runs/radius/all
# (or let Slurm run the merge: sbatch --dependency=afterok:JOBID --wrap "...").
#
#SBATCH --job-name=skyrelay-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --requeue
set -euo pipefail
: "${SWEEP:?set SWEEP to the sweep file}"
: "${OUT:?set OUT to the output directory}"
shards="${SLURM_ARRAY_TASK_COUNT:?run this as a job array (sbatch --array=1-N)}"
task="${SLURM_ARRAY_TASK_ID:?run this as a job array}"
# Array indices from 1: shard I of N takes the cells i with i mod N = I - 1.
first="${SLURM_ARRAY_TASK_MIN:-1}"
index=$((task - first + 1))
bin="${SKYRELAY:-target/release/skyrelay}"
mkdir -p "$OUT"
exec "$bin" sweep "$SWEEP" --out "$OUT/shard-$index" --shard "$index/$shards" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --resume --quiet
