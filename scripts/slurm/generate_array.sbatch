#!/usr/bin/env bash
# One dataset rendered by a SLURM job array: array task K of N runs
#     planet-nn generate --config $CONFIG --out $OUT --shard K/N --workers W [overrides]
# into one folder on a shared file system; each task writes manifest.K-of-N.json. When all
# tasks are done, `planet-nn merge-shards $OUT` checks the parts and writes manifest.json.
#
# Submit (contiguous array from 0; N = the array's size):
#     export CONFIG=configs/data/luna.yaml OUT=/shared/data/luna
#     jid=$(sbatch --parsable --array=0-63 scripts/slurm/generate_array.sbatch)
#     sbatch --dependency=afterok:$jid --wrap "planet-nn merge-shards $OUT"
# Arguments after the script name are config overrides (key=value). A task that fails or is
# preempted is resubmitted as the same index (sbatch --array=K ...): it resumes its part.
#
# Environment: CONFIG, OUT (required); PARTS (default SLURM_ARRAY_TASK_COUNT);
# WORKERS (default SLURM_CPUS_PER_TASK, else 1); PLANET_NN (the command, default planet-nn,
# e.g. "python -m planet_nn.cli"); PROGRESS=1 keeps the progress bars in the task's log.
# Outside SLURM it runs as plain bash with SLURM_ARRAY_TASK_ID (and PARTS or
# SLURM_ARRAY_TASK_COUNT) set, which is how the tests run it.
#
#SBATCH --job-name=planet-nn-generate
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=24:00:00
#SBATCH --output=generate_%A_%a.log
set -euo pipefail

: "${CONFIG:?set CONFIG to a data config, e.g. configs/data/luna.yaml}"
: "${OUT:?set OUT to the dataset folder shared by every task}"
: "${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=0-N-1) or set SLURM_ARRAY_TASK_ID}"
K=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
N=${PARTS:-${SLURM_ARRAY_TASK_COUNT:?set PARTS or SLURM_ARRAY_TASK_COUNT: the number of tasks}}
WORKERS=${WORKERS:-${SLURM_CPUS_PER_TASK:-1}}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
QUIET=--quiet
[[ "${PROGRESS:-0}" == 1 ]] && QUIET=
read -r -a PLANET_NN_CMD <<< "${PLANET_NN:-planet-nn}"

echo "task $K of $N on $(hostname): $CONFIG -> $OUT" >&2
exec "${PLANET_NN_CMD[@]}" generate --config "$CONFIG" --out "$OUT" --shard "$K/$N" \
    --workers "$WORKERS" $QUIET "$@"
