#!/bin/bash
# A farm beside the in-process limit, in one run (issue 19, docs/farms.md "Speed"):
#   - `phevsim farm` of 64 WLTC scenarios (0.1 s, `cdcs`, traces written, two local
#     workers), the whole command;
#   - the same 64 scenarios run in process back to back on each core: one loop of
#     `phevsim run --in-process` per core, the loops in parallel (the in-process limit);
#   - the farm with --no-files (what the traces cost it);
#   - the start-up of a process that uses no forecaster (`phevsim logger --help`).
# Usage: tests/bench/farm_limit.sh [PHEVSIM ...]   (default: build/orchestrator/phevsim)
# Several programs (e.g. an older build beside this one) are measured one after the
# other in the same run. Figures move +-30 % between runs on shared machines:
# compare lines of one run only.
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
programs=("$@")
[ ${#programs[@]} -eq 0 ] && programs=("$here/build/orchestrator/phevsim")
scenarios=64
cores=$(nproc)
scenario="$here/orchestrator/data/scenarios/wltc_cdcs.pbtxt"
work="$(mktemp -d /tmp/phevsim-farm-limit-XXXXXX)"
trap 'rm -rf "$work"' EXIT
export PHEVSIM_DDS_DOMAIN="${PHEVSIM_DDS_DOMAIN:-$((150 + $$ % 50))}"
steps_per_run=18000 # WLTC class 3b: 1800 s at 0.1 s
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }
rate() { awk -v s="$1" -v t="$2" 'BEGIN { printf "%.0f", s / t }'; }

cat > "$work/farm.pbtxt" <<FARM
name: "bench"
base_file: "$scenario"
sweep { field: "initial_soc_pct" range { from: 30 to: $((30 + scenarios - 1)) step: 1 } }
FARM

echo "machine: $cores cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); $scenarios WLTC scenarios"
for phevsim in "${programs[@]}"; do
  echo "== $phevsim"
  t0=$(now)
  for i in 1 2 3 4 5; do "$phevsim" logger --help > /dev/null; done
  printf "  %-52s %8.3f s\n" "start-up, \`phevsim logger --help\` (mean of 5)" \
    "$(awk -v t="$(since "$t0")" 'BEGIN { print t / 5 }')"
  rm -rf "$work/farm"
  t0=$(now)
  "$phevsim" farm "$work/farm.pbtxt" --out "$work/farm" --fresh --quiet > /dev/null
  farm_s=$(since "$t0")
  t0=$(now)
  "$phevsim" farm "$work/farm.pbtxt" --out "$work/farm_nofiles" --fresh --quiet --no-files > /dev/null
  nofiles_s=$(since "$t0")
  # The in-process loops run the scenario.pbtxt files the farm wrote.
  t0=$(now)
  for c in $(seq 0 $((cores - 1))); do
    (
      for i in $(seq $((c + 1)) "$cores" "$scenarios"); do
        dir=$(sed -n "$((i + 1))p" "$work/farm/bench.csv" | cut -d, -f2)
        "$phevsim" run "$work/farm/$dir/scenario.pbtxt" --in-process --quiet --out "$work/inproc/$dir" > /dev/null
      done
    ) &
  done
  wait
  limit_s=$(since "$t0")
  for dir in $(cut -d, -f2 "$work/farm/bench.csv" | tail -n +2); do
    cmp -s "$work/farm/$dir/trace.csv" "$work/inproc/$dir/trace.csv" || echo "  trace of $dir differs from in process"
    cmp -s "$work/farm/$dir/summary.json" "$work/inproc/$dir/summary.json" || echo "  summary of $dir differs"
  done
  rm -rf "$work/inproc"
  total=$((scenarios * steps_per_run))
  printf "  %-52s %8s s %10s scenario-steps/s\n" "farm, traces, whole command" "$farm_s" "$(rate $total "$farm_s")"
  printf "  %-52s %8s s %10s scenario-steps/s\n" "farm, --no-files, whole command" "$nofiles_s" \
    "$(rate $total "$nofiles_s")"
  printf "  %-52s %8s s %10s scenario-steps/s\n" "in process, $cores loops of \`run --in-process\`" "$limit_s" \
    "$(rate $total "$limit_s")"
  printf "  %-52s %8s %%\n" "farm / in-process limit" "$(awk -v f="$farm_s" -v l="$limit_s" 'BEGIN { printf "%.0f", 100 * l / f }')"
done
