#!/usr/bin/env bash
# One scenario over DDS measured from outside (issue 19, docs/dds-interface.md "Speed"):
# steps/s of `phevsim run` = 36,000 / (wall time of WLTC x3 - wall time of WLTC x1),
# so that start-up, loading and writing the files cancel out; for the build under
# test, optionally for a build from before (the old protocol), and in process; beside
# the bare Fast DDS loops of phevsim_bench in the same run (BM_DdsBareTickTwoPeers:
# three processes, the old hop pattern; BM_DdsBarePingPong: two processes, one round
# trip). Everything runs in a private network namespace (docs/architecture.md §6).
#
# usage: bash tests/bench/dds_window.sh BUILD_DIR [BEFORE_PHEVSIM] [ROUNDS]
#   BUILD_DIR        the build under test (its orchestrator/phevsim and tests/phevsim_bench)
#   BEFORE_PHEVSIM   a `phevsim` binary to compare with (e.g. a build of main), or "-"
#   ROUNDS           rounds of every measurement, interleaved (default 2); the best
#                    (least disturbed) of each is shown
set -euo pipefail
if [[ -z "${PHEVSIM_BENCH_IN_NETNS:-}" ]]; then
  exec unshare --net env PHEVSIM_BENCH_IN_NETNS=1 bash "$0" "$@"
fi
ip link set lo up

build=$(realpath "$1")
before=${2:--}
rounds=${3:-2}
source_dir=$(cd "$(dirname "$0")/../.." && pwd)
after="$build/orchestrator/phevsim"
bench="$build/tests/phevsim_bench"
export PHEVSIM_DDS_DOMAIN=$((10 + $$ % 200))
readonly steps_apart=36000 # WLTC class 3b: 18,000 steps of 0.1 s; x3 - x1

work=$(mktemp -d /tmp/phevsim-dds-window-XXXXXX)
trap 'rm -rf "$work"' EXIT
for n in 1 3; do
  cat >"$work/wltc_x$n.pbtxt" <<EOF
name: "wltc_x$n"
vehicle_file: "$source_dir/plant/data/vehicles/outlander_phev_2019.pbtxt"
cycle { library: "wltc_class3b" repeat: $n }
initial_soc_pct: 90
controller { name: "cdcs" }
EOF
done

# Wall time in seconds of one `phevsim run` (files written, as a user runs it);
# nothing when the run failed (e.g. its services not READY in time on a busy machine).
wall() {
  local bin=$1 n=$2
  shift 2
  local t0 t1
  t0=$(date +%s.%N)
  "$bin" run "$work/wltc_x$n.pbtxt" --quiet --out "$work/out" "$@" >/dev/null || return 0
  t1=$(date +%s.%N)
  echo "$t1 - $t0" | bc -l
}
best() { printf '%s\n' "$@" | sort -g | head -1; }

declare -A times
labels=(after in_process)
[[ "$before" != "-" ]] && labels=(before after in_process)
for ((r = 0; r < rounds; ++r)); do
  for label in "${labels[@]}"; do
    case $label in
      before) bin=$before extra=() ;;
      after) bin=$after extra=() ;;
      in_process) bin=$after extra=(--in-process) ;;
    esac
    for n in 1 3; do
      t=$(wall "$bin" "$n" "${extra[@]}")
      echo "round $((r + 1)): $label WLTC x$n: ${t:-failed} s" >&2
      times[$label.$n]+=" $t"
    done
  done
  "$bench" --benchmark_filter='BM_DdsBare(TickTwoPeers|PingPong)' --benchmark_format=csv 2>/dev/null |
    awk -F, '/BM_DdsBare/ { for (i = 1; i <= NF; ++i) if ($i ~ /^[0-9.e+]+$/) v = $i; gsub(/"/, "", $1); print $1, v }' \
      >>"$work/bare.txt"
  sed -n "$((2 * r + 1)),\$p" "$work/bare.txt" | sed "s/^/round $((r + 1)): /" >&2
done

echo "one scenario, steps/s = $steps_apart / (wall(WLTC x3) - wall(WLTC x1)), best of $rounds rounds, same run:"
for label in "${labels[@]}"; do
  # shellcheck disable=SC2086
  t1=$(best ${times[$label.1]})
  # shellcheck disable=SC2086
  t3=$(best ${times[$label.3]})
  printf '  %-28s x1 %7.2f s  x3 %7.2f s  %10.0f steps/s\n' "phevsim run ($label)" "$t1" "$t3" \
    "$(echo "$steps_apart / ($t3 - $t1)" | bc -l)"
done
for name in BM_DdsBareTickTwoPeers BM_DdsBarePingPong; do
  rate=$(awk -v n="$name" '$1 ~ n { print $2 }' "$work/bare.txt" | sort -g | tail -1)
  printf '  %-28s %36.0f steps/s\n' "$name" "$rate"
done
