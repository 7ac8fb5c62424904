#!/bin/bash
# The 3D impact as a chain of Slurm jobs: each job runs until shortly before
# its wall-time limit, writes a checkpoint on SIGTERM, exits with code 4 and
# resubmits this script, which restarts from the checkpoint. The chain ends
# when the run reaches its end time (exit 0), fails (any other code), or
# after MAX_JOBS jobs. See docs/cluster.md.
#
#   scripts/slurm/submit.sh input/impact3d.toml 32     # sized to the scene (ranks x threads)
#   sbatch scripts/slurm/impact3d.sbatch                  # the defaults below, from the repository root
#   SCENE=input/impact3d.toml OUT=out/impact3d THREADS=4 sbatch --ntasks=8 --cpus-per-task=4 scripts/slurm/impact3d.sbatch
#
# The default size, 4 ranks x 1 thread, suits the shipped 25k-particle 3D
# drop; submit.sh sizes a scene from `dropmpi check SCENE --cores C`.
#SBATCH --job-name=dropmpi-impact3d
#SBATCH --nodes=1
#SBATCH --ntasks=4
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
# Site lines (uncomment and fill in):
##SBATCH --account=PROJECT
##SBATCH --partition=PARTITION
##SBATCH --qos=QOS
# SIGTERM to every task 5 minutes before the limit: time for the rest of the
# running step and the checkpoint write.
#SBATCH --signal=TERM@300
#SBATCH --output=dropmpi-impact3d-%j.log
set -uo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
# Site environment (the MPI and parallel HDF5 dropmpi was built against):
# module load gcc openmpi hdf5-parallel
SCENE=${SCENE:-input/impact3d.toml}
THREADS=${THREADS:-${SLURM_CPUS_PER_TASK:-1}}
# The PMI srun speaks to the ranks: pmix for Open MPI built with PMIx,
# pmi2 for MPICH (`srun --mpi=list` names what the site has).
SRUN_MPI=${SRUN_MPI:-pmi2}
OUT=${OUT:-out/impact3d}
# The ranks' grid (decomposition.slabs_per_column: 1 plain slabs, 0 the most
# nearly square, k columns of k slabs...); unset keeps the scene's.
SLABS_PER_COLUMN=${SLABS_PER_COLUMN:-}
MAX_JOBS=${MAX_JOBS:-20}
JOB_INDEX=${JOB_INDEX:-1}
# Also a checkpoint every 30 minutes, against a node failure.
args=(--output "$OUT" --threads "$THREADS" --set checkpoint.every_minutes=30)
if [ -n "$SLABS_PER_COLUMN" ]; then
  args+=(--set "decomposition.slabs_per_column=$SLABS_PER_COLUMN")
fi
if [ -f "$OUT/checkpoint.h5" ]; then
  args+=(--restart "$OUT/checkpoint.h5")
fi
rm -f "$OUT/run-status"
echo "dropmpi chain job $JOB_INDEX of at most $MAX_JOBS: $SCENE ${args[*]}"
# srun delivers --signal to every task; with a site mpirun instead, use
# "#SBATCH --signal=B:TERM@300" and forward it: trap 'kill -TERM $pid' TERM
# (Open MPI's mpirun then needs OMPI_MCA_odls_base_sigkill_timeout=135 or so:
# it passes SIGTERM on that many seconds late and kills as many seconds
# after; the default 1 s does not fit a checkpoint. docs/cluster.md).
RUST_LOG=${RUST_LOG:-info} srun --mpi="$SRUN_MPI" --cpus-per-task="$THREADS" dropmpi "$SCENE" "${args[@]}" &
pid=$!
wait $pid
code=$?
# A signal interrupts wait; the run is still writing its checkpoint.
while kill -0 $pid 2>/dev/null; do wait $pid; code=$?; done
# The run's own record of how it ended (srun's code is the largest of the
# tasks' codes; a launcher that was signalled itself may report 0).
if [ -f "$OUT/run-status" ]; then
  code=$(cut -d' ' -f1 "$OUT/run-status")
fi
case $code in
  0) echo "dropmpi: the run reached its end" ;;
  4)
    if [ "$JOB_INDEX" -ge "$MAX_JOBS" ]; then
      echo "dropmpi: stopped at the time limit; MAX_JOBS=$MAX_JOBS reached, not resubmitting" >&2
      exit 4
    fi
    echo "dropmpi: stopped at the time limit with a checkpoint; resubmitting"
    SCENE=$SCENE OUT=$OUT THREADS=$THREADS SLABS_PER_COLUMN=$SLABS_PER_COLUMN MAX_JOBS=$MAX_JOBS JOB_INDEX=$((JOB_INDEX + 1)) \
      sbatch --export=ALL --ntasks="${SLURM_NTASKS:-4}" --cpus-per-task="$THREADS" scripts/slurm/impact3d.sbatch
    ;;
  *) echo "dropmpi: failed with exit code $code (1 I/O, 2 bad input, 3 unstable); not resubmitting" >&2; exit $code ;;
esac
