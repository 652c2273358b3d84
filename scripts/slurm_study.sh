#!/bin/bash
# Runs a shearlab study as a Slurm job array: task K of N runs share K/N of the
# cases into one output directory on a shared file system; each finished case
# is written atomically, so tasks never disturb each other, and a task that
# is killed (time limit, pre-emption) resumes where it stopped when resubmitted.
#
#   sbatch --array=1-16 scripts/slurm_study.sh data/studies/table2.json /scratch/$USER/table2
#   # when every task has ended (or chain it: --dependency=afterany:<jobid>):
#   build/shearlab study collect /scratch/$USER/table2
#
# Environment: SHEARLAB (the binary, default build/shearlab), SHEARLAB_CACHE
# (packing cache; put it on the shared file system so tasks share packings).
# A case uses one core (--threads 1) unless told otherwise: on the 580-particle
# calibrated case threads inside a case do not pay (see data/studies/README.md).
#SBATCH --job-name=shearlab-study
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=1G
#SBATCH --time=12:00:00
#SBATCH --output=shearlab-study-%A_%a.log
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --array=1-N $0 STUDY.json OUT_DIR" >&2
  exit 2
fi
study=$1
out=$2
: "${SLURM_ARRAY_TASK_ID:?run this script with sbatch --array=1-N}"
count=${SLURM_ARRAY_TASK_COUNT:-1}
first=${SLURM_ARRAY_TASK_MIN:-1}
share=$((SLURM_ARRAY_TASK_ID - first + 1))
exec "${SHEARLAB:-build/shearlab}" study "$study" --out "$out" --shard "$share/$count" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --threads 1
