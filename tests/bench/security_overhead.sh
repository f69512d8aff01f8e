#!/bin/bash
# What DDS Security costs (docs/security.md), in one run, alternating plain and secured
# so that both see the same machine load:
#   - lock-step steps/s of one scenario through plant, controller and logger processes
#     (phevsim_bench BM_DdsLockStepSimulation: from the first step to the last), with and
#     without $PHEVSIM_DDS_SECURITY;
#   - farm scenario-steps/s while stepping (what `phevsim farm` prints) of a farm of
#     FARM_SIZE WLTC scenarios on 2 local workers, with and without --security.
# Usage: tests/bench/security_overhead.sh [BUILD_DIR] [FARM_SIZE=8] [REPEATS=3]
# Prints each pair with its ratio secured / plain, then the medians (the issue's target:
# farm >= 70 %).
# Local transports as every default run (shared memory and UDP on 127.0.0.1); figures
# move +-30 % between runs on shared machines: compare lines of one run only.
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$here/build}"
farm_size="${2:-8}"
repeats="${3:-3}"
phevsim="$build/orchestrator/phevsim"
bench="$build/tests/phevsim_bench"
scenario="$here/orchestrator/data/scenarios/wltc_cdcs.pbtxt"
work="$(mktemp -d /tmp/phevsim-security-bench-XXXXXX)"
trap 'rm -rf "$work"' EXIT
export PHEVSIM_DDS_DOMAIN="${PHEVSIM_DDS_DOMAIN:-$((150 + $$ % 50))}"
unset PHEVSIM_DDS_SECURITY

"$phevsim" security init "$work/sec" > /dev/null
cat > "$work/farm.pbtxt" <<FARM
name: "security_bench"
base_file: "$scenario"
sweep { field: "initial_soc_pct" range { from: 30 to: $((30 + farm_size - 1)) step: 1 } }
FARM

lock_step() {  # [security dir]: steps/s
  if [ -n "${1:-}" ]; then export PHEVSIM_DDS_SECURITY="$1"; fi
  # Registered twice (tests/bench/dds_bench.cpp): the second, warm one counts.
  "$bench" --benchmark_filter='BM_DdsLockStepSimulation/' --benchmark_format=csv 2> /dev/null |
    sed -nE 's/.*BM_DdsLockStepSimulation.*,([0-9.e+]+)$/\1/p' | tail -1
  unset PHEVSIM_DDS_SECURITY
}
farm() {  # name [security dir]: scenario-steps/s while stepping
  local extra=()
  [ -n "${2:-}" ] && extra=(--security "$2")
  "$phevsim" farm "$work/farm.pbtxt" --out "$work/farm_$1" --fresh --workers 2 --no-files "${extra[@]}" |
    head -1 | sed -E 's/.*\(([0-9]+) scenario-steps\/s\).*/\1/'
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.0f", 100 * a / b }'; }
median() { sort -n | awk '{ v[n++] = $1 } END { printf "%.0f", n % 2 ? v[(n - 1) / 2] : (v[n / 2 - 1] + v[n / 2]) / 2 }'; }

echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), farm of $farm_size WLTC (18,000 steps each), $repeats repeats"
lp=(); ls=(); fp=(); fs=(); lr=(); fr=()
for r in $(seq "$repeats"); do
  if [ -x "$bench" ]; then
    lp+=("$(lock_step)")
    ls+=("$(lock_step "$work/sec")")
    printf "lock step, repeat %d: plain %10.0f steps/s, secured %10.0f steps/s: %s %%\n" "$r" "${lp[-1]}" "${ls[-1]}" \
      "$(ratio "${ls[-1]}" "${lp[-1]}")"
    lr+=("$(ratio "${ls[-1]}" "${lp[-1]}")")
  fi
  fp+=("$(farm "plain_$r")")
  fs+=("$(farm "secured_$r" "$work/sec")")
  printf "farm,      repeat %d: plain %10s scenario-steps/s, secured %10s scenario-steps/s: %s %%\n" "$r" "${fp[-1]}" \
    "${fs[-1]}" "$(ratio "${fs[-1]}" "${fp[-1]}")"
  fr+=("$(ratio "${fs[-1]}" "${fp[-1]}")")
done
# Medians over the repeats: of the pairs' ratios (the two runs of a pair share the
# machine's load, which changes between pairs), and of each column.
if [ ${#lp[@]} -gt 0 ]; then
  a=$(printf "%s\n" "${ls[@]}" | median); b=$(printf "%s\n" "${lp[@]}" | median)
  echo "lock step: median of the pair ratios $(printf "%s\n" "${lr[@]}" | median) %;" \
    "medians secured / plain = $a / $b steps/s = $(ratio "$a" "$b") %"
else
  echo "lock step: $bench not built (cmake --build BUILD --target phevsim_bench)"
fi
a=$(printf "%s\n" "${fs[@]}" | median); b=$(printf "%s\n" "${fp[@]}" | median)
echo "farm:      median of the pair ratios $(printf "%s\n" "${fr[@]}" | median) % (target >= 70 %);" \
  "medians secured / plain = $a / $b scenario-steps/s = $(ratio "$a" "$b") %"
