#!/usr/bin/env bash
# Submit the impact chain (impact3d.sbatch) with ranks x threads and the grid
# of the ranks sized to the scene: the split of the node's cores the scaling
# model predicts fastest (`dropmpi check SCENE --cores C`, read by
# scripts/cluster/layout.sh).
#
#   scripts/slurm/submit.sh SCENE [CORES_PER_NODE] [OUT]
#   scripts/slurm/submit.sh input/impact3d.toml 64 out/impact3d
set -euo pipefail
cd "$(dirname "$0")/../.."
scene=${1:?usage: submit.sh SCENE [CORES_PER_NODE] [OUT]}
cores=${2:-32}
out=${3:-out/$(basename "$scene" .toml)}
read -r ranks threads per_column < <(scripts/cluster/layout.sh "$scene" "$cores")
echo "submitting $scene: $ranks ranks x $threads threads ($per_column slabs per column) on one node of $cores cores, output $out"
SCENE=$scene OUT=$out THREADS=$threads SLABS_PER_COLUMN=$per_column sbatch --export=ALL --nodes=1 --ntasks="$ranks" \
  --cpus-per-task="$threads" scripts/slurm/impact3d.sbatch
