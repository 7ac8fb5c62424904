#!/bin/bash
# A parameter sweep as a Slurm job array, one job per value: by default the
# paper's speed sweep of the 2D impact (0.3, 0.65 and 0.8 m/s), each on 2
# ranks, written to out/sweep/KEY-VALUE. Each job is an ordinary run; rerun
# a failed value with --array=INDEX.
#
#   sbatch scripts/slurm/sweep.sbatch
#   KEY=units.speed VALUES='"0.5 m/s" "1.0 m/s"' sbatch --array=0-1 scripts/slurm/sweep.sbatch
#   KEY=wall.contact_angle VALUES="100 150 170" sbatch --array=0-2 scripts/slurm/sweep.sbatch
#
# Keep --array=0-(number of VALUES - 1).
#SBATCH --job-name=dropmpi-sweep
#SBATCH --array=0-2
#SBATCH --nodes=1
#SBATCH --ntasks=2
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --signal=TERM@300
#SBATCH --output=dropmpi-sweep-%A_%a.log
# Site lines (uncomment and fill in):
##SBATCH --account=PROJECT
##SBATCH --partition=PARTITION
set -uo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
# module load gcc openmpi hdf5-parallel
SCENE=${SCENE:-input/impact.toml}
KEY=${KEY:-units.speed}
VALUES=${VALUES:-'"0.3 m/s" "0.65 m/s" "0.8 m/s"'}
SRUN_MPI=${SRUN_MPI:-pmi2}
eval "values=($VALUES)"
index=${SLURM_ARRAY_TASK_ID:?this script runs as a job array (sbatch --array=...)}
if [ "$index" -ge "${#values[@]}" ]; then
  echo "sweep: array index $index has no value (VALUES has ${#values[@]})" >&2
  exit 2
fi
value=${values[$index]}
# A value with spaces or quotes ("0.3 m/s") is a TOML string; a number is itself.
if [[ "$value" =~ ^-?[0-9.eE+-]+$ ]]; then set_value="$KEY=$value"; else set_value="$KEY=\"$value\""; fi
tag=$(tr -c 'A-Za-z0-9.\n-' '_' <<< "$KEY-$value")
OUT=${OUT_ROOT:-out/sweep}/$tag
args=(--output "$OUT" --set "$set_value" --threads "${SLURM_CPUS_PER_TASK:-1}")
if [ -f "$OUT/checkpoint.h5" ]; then
  args+=(--restart "$OUT/checkpoint.h5")
fi
echo "sweep job $index: $SCENE --set $set_value -> $OUT"
RUST_LOG=${RUST_LOG:-info} srun --mpi="$SRUN_MPI" dropmpi "$SCENE" "${args[@]}"
code=$?
[ -f "$OUT/run-status" ] && code=$(cut -d' ' -f1 "$OUT/run-status")
echo "sweep job $index: exit $code (0 done, 4 stopped at the time limit with a checkpoint: resubmit this index)"
exit "$code"
