#!/usr/bin/env bash
# The blended-trip table of docs/energy-management.md (issue 11): the 20 kWh car from
# 90 % SOC at 25 °C on trips longer than, and within, the electric range; fuzzy_ml, cdcs
# and ecms with their default parameters (final SOC target 25 %), and DP re-solved to
# a controller's own final SOC (by default fuzzy_ml's; ecms's too with DP_FOR). Gaps
# are on the SOC-corrected fuel: against the DP run at the same final SOC the residual
# is < 0.1 point, so the rate hardly matters; "vs cdcs" and "vs ecms" compare runs that
# end a few points apart, at the stated rate (247 g/kWh for this car).
#
# usage: controller/tuning/blended_table.sh [PHEVSIM_BINARY] [TRIP ...]
#   PHEVSIM_BINARY  default: build/orchestrator/phevsim
#   TRIP            cycle:repeat, default: the evaluation trips of issue 11
#   CONTROLLERS     environment, default "fuzzy_ml cdcs ecms"; DP_FOR (default
#                   "fuzzy_ml"): the controllers whose final SOC DP is re-solved to.
#   FUZZY_EXTRA     environment: text added inside fuzzy_ml { } (e.g. rules_file: "...")
#   SOC0, VEHICLE   environment: start SOC (default 90), vehicle file (the 20 kWh car)
#   KEEP_DIR        environment: keep the scenarios and summaries there
# Runs one after the other, in-process (DP dominates: about 1 to 2 minutes per DP run
# from 90 % on the longer trips).
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
phevsim="${1:-$here/build/orchestrator/phevsim}"
shift || true
trips=("$@")
if [ ${#trips[@]} -eq 0 ]; then
  trips=(wltc_class3b:1 wltc_class3b:2 wltc_class3b:3 wltc_class3b:4 wltc_class3b:5 wltc_class3b:6
         udds:4 udds:8 artemis_rural:3 artemis_motorway_150:2 tsdc_trip42648_grade:3)
fi
controllers=(${CONTROLLERS:-fuzzy_ml cdcs ecms})
dp_for=" ${DP_FOR:-fuzzy_ml} "
soc0="${SOC0:-90}"
vehicle="${VEHICLE:-$here/plant/data/vehicles/outlander_phev_20kwh.pbtxt}"
if [ -n "${KEEP_DIR:-}" ]; then
  tmp="$KEEP_DIR"; mkdir -p "$tmp"
else
  tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
fi

run() {  # name cycle repeat controller-block -> summary path
  local name="$1"
  cat > "$tmp/$name.pbtxt" <<EOT
name: "$name"
vehicle_file: "$vehicle"
cycle { library: "$2" repeat: $3 }
initial_soc_pct: $soc0
ambient_temperature_C: 25
controller { $4 }
output { write_trace: false }
EOT
  "$phevsim" run "$tmp/$name.pbtxt" --in-process --out "$tmp/$name" --quiet >/dev/null 2>"$tmp/$name.err" ||
    { echo "run $name failed: $(cat "$tmp/$name.err")" >&2; return 1; }
  echo "$tmp/$name/summary.json"
}
final_soc() { /usr/bin/python3 -c "import json,sys; print(round(json.load(open(sys.argv[1]))['final_soc_pct'], 3))" "$1"; }

rows=()
for trip in "${trips[@]}"; do
  cyc="${trip%%:*}" rep="${trip##*:}"
  for ctl in "${controllers[@]}"; do
    block="name: \"$ctl\""
    [ "$ctl" = fuzzy_ml ] && [ -n "${FUZZY_EXTRA:-}" ] && block="$block fuzzy_ml { $FUZZY_EXTRA }"
    f="$(run "${cyc}_${rep}_$ctl" "$cyc" "$rep" "$block")"
    d=-
    if [[ "$dp_for" == *" $ctl "* ]]; then
      d="$(run "${cyc}_${rep}_dp_$ctl" "$cyc" "$rep" "name: \"dp\" dp { final_soc_pct: $(final_soc "$f") }")"
    fi
    rows+=("$trip" "$ctl" "$f" "$d")
  done
done

/usr/bin/python3 - "${rows[@]}" <<'PY'
import json, sys
a = sys.argv[1:]
rows = [a[i:i + 4] for i in range(0, len(a), 4)]
def load(p): return json.load(open(p)) if p != "-" else None
by_trip = {}
for trip, ctl, f, d in rows: by_trip.setdefault(trip, {})[ctl] = (load(f), load(d))
print("| trip | km | controller | SOC-corr. L/100km | final SOC % | starts/km | DP same SOC L/100km | DP starts/km | vs DP | vs cdcs | vs ecms |")
print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
K = "fuel_soc_corrected_L_per_100km"
for trip, ctls in by_trip.items():
    cd = ctls.get("cdcs", (None, None))[0]
    ec = ctls.get("ecms", (None, None))[0]
    for ctl, (s, dp) in ctls.items():
        mark = " ¹" if s.get('cycle_not_followed') else ""
        pct = lambda x, y: f"{100 * (x / y - 1):+.1f} %" if y else "–"
        vs_dp = pct(s[K], dp[K]) if dp else "–"
        dp_l = f"{dp[K]:.3f}" if dp else "–"
        dp_st = f"{dp.get('engine_starts_per_km', 0):.2f}" if dp else "–"
        vs_cd = pct(s[K], cd[K]) if cd and ctl != "cdcs" else ""
        vs_ec = pct(s[K], ec[K]) if ec and ctl != "ecms" else ""
        print(f"| {trip.replace(':', ' × ')} | {s['distance_km']:.1f} | {ctl}{mark} | {s[K]:.3f} | {s['final_soc_pct']:.1f} | "
              f"{s.get('engine_starts_per_km', 0):.2f} | {dp_l} | {dp_st} | {vs_dp} | {vs_cd} | {vs_ec} |")
PY
