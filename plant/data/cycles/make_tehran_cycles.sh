#!/bin/sh
# Remakes tehran_1.csv ... tehran_6.csv: synthetic real-world-like cycles with the
# statistics the paper's Table 2 gives for its six recorded Tehran routes, under the
# self-consistent reading of that table (PROVENANCE.md, docs/cycles.md):
#   - the average speed row is the average *driving* speed, km/h (distance / driving time);
#   - the distance row is average speed (km/h) x driving time (s), i.e. 3.6 x the distance
#     in metres: the distance used here is the row value / 3.6, in km.
# The paper's driving time D and stop time S add up to its total time T; phevsim's 1 Hz
# definitions (cycle_stats) give a driving time of T - S + 1 s, 1 s (<= 0.1 %) more.
# Hilliness 2.5 % RMS grade for all six: Tehran lies on the slope of the Alborz, rising
# roughly 900 m (south) to 1800 m (north) over some 30 km, ~3 % on average; the paper
# gives no grade figures, so this is a stated assumption.
#
# Usage: plant/data/cycles/make_tehran_cycles.sh [PHEVSIM]   (PHEVSIM: the phevsim binary,
# default $PHEVSIM or 'phevsim' on PATH). Writes into the folder of this script.
set -eu
PHEVSIM_BIN=${1:-${PHEVSIM:-phevsim}}
cd "$(dirname "$0")"

# name       total-s stop-s stops avg-driving-kmh max-kmh distance-km (= Table 2 row / 3.6 / 1000) seed
synth() {
  "$PHEVSIM_BIN" cycle synth --total-time-s "$2" --stop-time-s "$3" --stops "$4" \
    --avg-driving-speed-kmh "$5" --max-speed-kmh "$6" --distance-km "$7" \
    --hilliness-pct 2.5 --seed "$8" --name "$1" --out "$1.csv"
}
synth tehran_1 1822   87  2 38.45 86.39 18.53176 1   # 66714.34 / 3.6 = 18531.76 m
synth tehran_2 2588  318 25  7.88 72.67  4.97104 2   # 17895.76 / 3.6 =  4971.04 m
synth tehran_3 1975  141  4 18.59 53.23  9.47136 3   # 34096.90 / 3.6 =  9471.36 m
synth tehran_4 4485 1598  3 44.59 94.15 35.75877 4   # 128731.56 / 3.6 = 35758.77 m
synth tehran_5  969   38  1 43.97 98.30 11.37134 5   # 40936.84 / 3.6 = 11371.34 m
synth tehran_6 1468  100  3 34.04 79.81 12.93655 6   # 46571.59 / 3.6 = 12936.55 m
