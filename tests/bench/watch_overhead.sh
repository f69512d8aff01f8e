#!/bin/bash
# What watching costs a run: steps per second of one `phevsim run` over DDS (WLTC class
# 3b three times: 54,000 steps of 0.1 s, controller `cdcs`, plant, controller and logger
# processes) with no watcher, with one `phevsim monitor`, and with `phevsim dashboard`
# and a headless Chromium page connected to it (tests/bench/dashboard_viewer.cjs). The
# three are interleaved, REPEAT rounds, and the median of each is compared with the
# unwatched one. Everything runs in a private network namespace (unshare -n: only the
# loopback interface), so no DDS or HTTP traffic can leave it.
# Usage: tests/bench/watch_overhead.sh [BUILD_DIR] [REPEAT]   (as root; deploy/dev.sh bench)
# Figures move +-30 % between runs on shared machines: compare lines of one run only.
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$here/build}"
repeat="${2:-3}"
if [ -z "${PHEVSIM_WATCH_BENCH_NETNS:-}" ]; then
  exec env PHEVSIM_WATCH_BENCH_NETNS=1 unshare -n bash -c 'ip link set lo up && exec bash "$0" "$@"' "$0" "$build" "$repeat"
fi
phevsim="$build/orchestrator/phevsim"
playwright="$build/orchestrator/dashboard_web/node_modules/playwright-core"
work="$(mktemp -d /tmp/phevsim-watch-bench-XXXXXX)"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
export PHEVSIM_DDS_DOMAIN="${PHEVSIM_DDS_DOMAIN:-$((150 + $$ % 50))}"
steps=54000
cat > "$work/scenario.pbtxt" <<SCEN
name: "watch_bench"
vehicle_file: "$here/plant/data/vehicles/outlander_phev_2019.pbtxt"
cycle { library: "wltc_class3b" repeat: 3 }
initial_soc_pct: 90
controller { name: "cdcs" }
SCEN

seconds() { local t0 t1; t0=$(date +%s.%N); "$@" > /dev/null 2>&1; t1=$(date +%s.%N); awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }'; }
one_run() { seconds "$phevsim" run "$work/scenario.pbtxt" --quiet --out "$work/out"; }
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
wait_for() { for _ in $(seq 1 300); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done; echo "timed out waiting for '$2' in $1" >&2; cat "$1" >&2; exit 1; }

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); $repeat rounds; DDS domain $PHEVSIM_DDS_DOMAIN"
: > "$work/none"; : > "$work/monitor"; : > "$work/dashboard"
for round in $(seq 1 "$repeat"); do
  one_run >> "$work/none"

  "$phevsim" monitor > "$work/monitor.out" 2>&1 &
  pids+=($!); m=$!
  sleep 1
  one_run >> "$work/monitor"
  kill "$m"; wait "$m" || true

  "$phevsim" dashboard --port 0 > "$work/dashboard.out" 2>&1 &
  pids+=($!); d=$!
  wait_for "$work/dashboard.out" "dashboard: http://"
  url=$(grep -m1 -o 'http://[^ ]*' "$work/dashboard.out")
  PHEVSIM_PLAYWRIGHT="$playwright" DASHBOARD_URL="$url" node "$here/tests/bench/dashboard_viewer.cjs" > "$work/viewer.out" 2>&1 &
  pids+=($!); v=$!
  wait_for "$work/viewer.out" "viewer: open"
  one_run >> "$work/dashboard"
  kill "$v"; wait "$v" || true
  kill "$d"; wait "$d" || true
  echo "round $round: $(tail -1 "$work/none") s, $(tail -1 "$work/monitor") s, $(tail -1 "$work/dashboard") s; the page had $(grep -o 'points [0-9]*' "$work/viewer.out" | cut -d' ' -f2) live points"
done

base=$(median < "$work/none")
for kind in none monitor dashboard; do
  t=$(median < "$work/$kind")
  awk -v k="$kind" -v t="$t" -v b="$base" -v s="$steps" 'BEGIN {
    label = (k == "none") ? "no watcher" : (k == "monitor") ? "1 phevsim monitor" : "phevsim dashboard + 1 browser page"
    printf "%-36s %8.0f steps/s (median %.2f s)  ratio to unwatched %.3f\n", label, s / t, t, b / t }'
done
