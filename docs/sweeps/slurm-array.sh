#!/usr/bin/env bash
# One shard of a quadmpc sweep per Slurm array task. quadmpc reads the
# shard from SLURM_ARRAY_TASK_ID, _MIN, _STEP and _COUNT (docs/sweeps.md,
# 'On a cluster'), so every task runs the same command line.
#
#   sbatch docs/sweeps/slurm-array.sh
#   # when every task is done:
#   quadmpc sweep merge runs/sweep-gust/shard-* --out runs/sweep-gust/merged
#
#SBATCH --job-name=quadmpc-sweep
#SBATCH --array=0-9
#SBATCH --cpus-per-task=4
#SBATCH --time=00:30:00
#SBATCH --output=quadmpc-sweep-%A_%a.log
set -euo pipefail

QUADMPC=${QUADMPC:-quadmpc}
SCENARIO=${SCENARIO:-scenarios/gust.toml}
SAMPLES=${SAMPLES:-10000}
OUT=${OUT:-runs/sweep-gust}

"$QUADMPC" sweep "$SCENARIO" --samples "$SAMPLES" --seed 1 \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --telemetry none \
    --out "$OUT/shard-$SLURM_ARRAY_TASK_ID"
