#!/usr/bin/env bash
# Regenerates the controller comparison tables of docs/energy-management.md:
# WLTC from 90, 70 and 50 % initial SOC, and every cycle of the library from 90 % and 30 %,
# with the controllers cdcs, fuzzy_ml and ecms side by side.
#
# usage: docs/energy_management_table.sh [PHEVSIM_BINARY]
#   PHEVSIM_BINARY   default: build/orchestrator/phevsim
# Each run is a temporary scenario (the 2019 vehicle, 25 °C, default controller
# parameters) written to a temporary folder; summary.json is read with python3.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
phevsim="${1:-$here/build/orchestrator/phevsim}"
vehicle="$here/plant/data/vehicles/outlander_phev_2019.pbtxt"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

run() {  # cycle soc controller -> one JSON summary path
  local cycle="$1" soc="$2" ctl="$3" name="${1}_${2}_${3}"
  cat > "$tmp/$name.pbtxt" <<EOT
name: "$name"
vehicle_file: "$vehicle"
cycle { library: "$cycle" }
initial_soc_pct: $soc
ambient_temperature_C: 25
controller { name: "$ctl" }
output { write_trace: false }
EOT
  "$phevsim" run "$tmp/$name.pbtxt" --in-process --out "$tmp/$name" --quiet >/dev/null
  echo "$tmp/$name/summary.json"
}

table() {  # title, then "cycle:soc" pairs
  local title="$1"; shift
  local files=()
  for pair in "$@"; do
    for ctl in cdcs fuzzy_ml ecms; do files+=("$(run "${pair%%:*}" "${pair##*:}" "$ctl")"); done
  done
  /usr/bin/python3 - "$title" "${files[@]}" <<'PY'
import json, sys
title, files = sys.argv[1], sys.argv[2:]
print(f"\n### {title}\n")
print("| cycle | SOC0 % | controller | fuel L/100km | elec kWh/100km | gasoline-eq total L/100km | SOC-corrected fuel L/100km | vs cdcs (corrected) | final SOC % | engine starts (per km) | CO2 g/km | HC g/km | CO g/km | NOx g/km |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
base = None
for f in files:
    s = json.load(open(f))
    g = lambda k: s.get(k, 0.0)
    if s["controller"] == "cdcs": base = g("fuel_soc_corrected_L_per_100km")
    rel = "" if s["controller"] == "cdcs" or not base else f"{100 * (g('fuel_soc_corrected_L_per_100km') / base - 1):+.1f} %"
    print(f"| {s['cycle']} | {g('initial_soc_pct'):.0f} | {s['controller']} | {g('fuel_L_per_100km'):.2f} | "
          f"{g('electricity_kWh_per_100km'):.2f} | {g('total_gasoline_equivalent_L_per_100km'):.2f} | "
          f"{g('fuel_soc_corrected_L_per_100km'):.2f} | {rel} | {g('final_soc_pct'):.1f} | "
          f"{int(g('engine_starts'))} ({g('engine_starts_per_km'):.2f}) | {g('co2_g_per_km'):.1f} | {g('hc_g_per_km'):.3f} | "
          f"{g('co_g_per_km'):.3f} | {g('nox_g_per_km'):.3f} |")
PY
}

table "WLTC (class 3b) from 90, 70 and 50 % SOC" wltc_class3b:90 wltc_class3b:70 wltc_class3b:50
cycles=()
for c in $("$phevsim" cycle list | awk 'NR>0 && $1 ~ /^[a-z0-9_]+$/ {print $1}'); do cycles+=("$c:90"); done
table "Every library cycle from 90 % SOC" "${cycles[@]}"
low=("${cycles[@]/%:90/:30}")
table "Every library cycle from 30 % SOC (battery short: charge-sustaining from the start)" "${low[@]}"
