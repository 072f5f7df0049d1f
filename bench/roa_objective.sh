#!/usr/bin/env bash
# ROA growth with the soft-area objective (the default) against the shaping term with the
# settings lyap used before it (roa_objective = shaping, grow_lr 1e-3, the paper's training and
# check grids, double training passes), in one run on one machine (bench/compare_training.sh).
# Usage: bench/roa_objective.sh [BUILD_DIR] [SEEDS] [SYSTEM...]
#   SEEDS: comma-separated (default 10,11,12,13,14); SYSTEM: pendulum, path_following
set -euo pipefail
here=$(dirname "$0")
build=${1:-build}
seeds=${2:-10,11,12,13,14}
shift 2 || shift $# || true
systems=("$@")
[ ${#systems[@]} -gt 0 ] || systems=(pendulum path_following)
for system in "${systems[@]}"; do
  # The paper's delta_learn and the check grid lyap used with it.
  case "$system" in
    pendulum) grids="--set learn_spacing=0.02 --set check_spacing=0.01" ;;
    path_following) grids="--set learn_spacing=0.005 --set check_spacing=0.002" ;;
    *) grids="" ;;
  esac
  "$here/compare_training.sh" "$build" "$seeds" \
    "shaping=--set roa_objective=shaping --set grow_lr=0.001 --set train_precision=float64 $grids" \
    "soft_area=" -- "$system"
done
