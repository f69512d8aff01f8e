#!/bin/bash
# Farm throughput from 1 to 64 WLTC scenarios (0.1 s steps, baseline controller `cdcs`,
# local workers), beside the single-scenario loops measured in the same run:
#   - one scenario in process (`phevsim run --in-process`),
#   - one scenario in DDS lock step through plant, controller and logger processes
#     (`phevsim run`).
# Usage: tests/bench/farm_scaling.sh [BUILD_DIR] [WORKERS]   (deploy/dev.sh bench runs it)
# Prints scenario-steps per second: "stepping" from the farm's first assignment to its
# last result, "in all" for the whole command (start of the worker and logger
# processes included, like the single-scenario lines). Figures move +-30 % between
# runs on shared machines: compare lines of one run only.
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$here/build}"
workers="${2:-2}"
phevsim="$build/orchestrator/phevsim"
scenario="$here/orchestrator/data/scenarios/wltc_cdcs.pbtxt"
work="$(mktemp -d /tmp/phevsim-farm-bench-XXXXXX)"
trap 'rm -rf "$work"' EXIT
export PHEVSIM_DDS_DOMAIN="${PHEVSIM_DDS_DOMAIN:-$((150 + $$ % 50))}"

steps_per_run=18000   # WLTC class 3b: 1800 s at 0.1 s
seconds() { local t0 t1; t0=$(date +%s.%N); "$@" > /dev/null; t1=$(date +%s.%N); awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }'; }
rate() { awk -v s="$1" -v t="$2" 'BEGIN { printf "%.0f", s / t }'; }

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), workers: $workers"
t=$(seconds "$phevsim" run "$scenario" --in-process --quiet --out "$work/inproc")
printf "%-44s %12s scenario-steps/s\n" "1 scenario in process (whole command)" "$(rate "$steps_per_run" "$t")"
t=$(seconds "$phevsim" run "$scenario" --quiet --out "$work/dds")
printf "%-44s %12s scenario-steps/s\n" "1 scenario, DDS lock step (whole command)" "$(rate "$steps_per_run" "$t")"

for n in 1 2 4 8 16 32 64; do
  cat > "$work/farm.pbtxt" <<FARM
name: "bench"
base_file: "$scenario"
sweep { field: "initial_soc_pct" range { from: 30 to: $((30 + n - 1)) step: 1 } }
FARM
  for files in with without; do
    extra=(); [ "$files" = without ] && extra=(--no-files)
    line=$("$phevsim" farm "$work/farm.pbtxt" --out "$work/farm_${n}_$files" --fresh --workers "$workers" "${extra[@]}" | head -1)
    rate=$(echo "$line" | sed -E 's/.*\(([0-9]+) scenario-steps\/s\).*/\1/')
    all=$(echo "$line" | sed -E 's/.*, ([0-9.]+) s in all/\1/')
    printf "farm of %2d WLTC, %-7s traces: %9s scenario-steps/s stepping, %9s in all (%s s)\n" "$n" "$files" "$rate" \
      "$(rate $((n * steps_per_run)) "$all")" "$all"
  done
done
