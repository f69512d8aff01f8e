#!/usr/bin/env bash
# The lower layers stand without the middleware (docs/architecture.md §2): the source
# tree configured with Fast DDS made unfindable and PHEVSIM_WITH_DDS=OFF builds common,
# plant, controller, the forecaster's training and the simulation core.
# usage: check_no_dds_build.sh SOURCE_DIR SCRATCH_DIR [cmake arguments...]
set -euo pipefail
source_dir="$1"
scratch="$2"
shift 2
rm -rf "$scratch"
cmake -S "$source_dir" -B "$scratch" -DPHEVSIM_WITH_DDS=OFF -DBUILD_TESTING=OFF \
  -DCMAKE_DISABLE_FIND_PACKAGE_fastrtps=ON -DCMAKE_DISABLE_FIND_PACKAGE_fastcdr=ON "$@" >/dev/null
if grep -q -i "fastrtps_DIR:PATH=/" "$scratch/CMakeCache.txt"; then
  echo "check_no_dds_build: Fast DDS was found although it must not be" >&2
  exit 1
fi
cmake --build "$scratch" -j2 --target phevsim_common phevsim_plant phevsim_controller \
  phevsim_forecaster_training phevsim_sim
for target in phevsim_services phevsim_orchestration phevsim_cli phevsim; do
  if cmake --build "$scratch" --target "$target" >/dev/null 2>&1; then
    echo "check_no_dds_build: target $target exists without DDS" >&2
    exit 1
  fi
done
echo "check_no_dds_build: common, plant, controller, forecaster_training and sim built without Fast DDS"
