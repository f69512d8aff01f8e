#!/usr/bin/python3
"""Generate phevsim's engine and electric-machine map CSVs from the public ADVISOR data.

Usage (from anywhere, with Debian's interpreter; standard library only):

    /usr/bin/python3 plant/data/maps/make_maps.py [SHARED_DATA_DIR]

SHARED_DATA_DIR defaults to ../../../../shared/data relative to this script
(= /work/shared/data when the repository is /work/main). The CSVs are written
beside this script. Every scaling is explained in PROVENANCE.md.
"""

import csv
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_SHARED = os.path.normpath(os.path.join(HERE, "..", "..", "..", "..", "shared", "data"))

RPM_TO_RADPS = 2.0 * math.pi / 60.0

# ---- Engine: Mitsubishi 4B12 2.4 L Atkinson, paper Table 1 -------------------------
ENGINE_MAX_TORQUE_NM = 211.0         # paper Table 1: 211 N·m @ 4500 rpm
ENGINE_RATED_SPEED_RPM = 4500.0      # paper Table 1: 99 kW @ 4500 rpm
SOURCE_RATED_SPEED_RPM = 4000.0      # Prius NHW10 1.5 L: 43 kW @ 4000 rpm (top of its map)
ENGINE_IDLE_SPEED_RPM = 1000.0       # vehicle file idle speed: a map column is added there
MIN_ZERO_TORQUE_FUEL_GPS = 0.05      # floor of the extrapolated zero-torque (idle) fuel flow

# ---- Electric machines: paper Table 1 / facts file ---------------------------------
FRONT_MOTOR = dict(name="motor_front_60kW", rated_power_W=60e3, rated_torque_Nm=137.0, max_speed_rpm=13000.0)
REAR_MOTOR = dict(name="motor_rear_70kW", rated_power_W=70e3, rated_torque_Nm=195.0, max_speed_rpm=12000.0)
# Generator: ~70 kW (facts file S8 for the earlier car; an estimate). Torque chosen so
# that it can hold the engine's WOT torque through the 2.476 gear (211/2.476 = 85 N·m).
GENERATOR = dict(name="generator_70kW", rated_power_W=70e3, rated_torque_Nm=100.0, max_speed_rpm=12000.0)
LIMITS_SPEED_STEP_RPM = 250.0


def read_rows(path):
    with open(path, newline="") as f:
        return [dict((k, v) for k, v in row.items()) for row in csv.DictReader(f)]


def interp(x, xs, ys):
    """Piecewise-linear y(x); holds the end values outside [xs[0], xs[-1]]."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    for i in range(len(xs) - 1):
        if xs[i] <= x <= xs[i + 1]:
            w = (x - xs[i]) / (xs[i + 1] - xs[i])
            return ys[i] + w * (ys[i + 1] - ys[i])
    raise ValueError("unreachable")


def extrapolate(x, x0, y0, x1, y1):
    """Straight line through (x0, y0), (x1, y1) evaluated at x."""
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def fmt(v, digits=6):
    s = ("%." + str(digits) + "g") % v
    return "0" if s in ("-0", "0") else s


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(r) + "\n")
    print("wrote %s (%d rows)" % (os.path.relpath(path, HERE), len(rows)))


# ====================================================================================
def make_engine(shared):
    src = read_rows(os.path.join(shared, "engine_map_atkinson_1p5L_prius_nhw10.csv"))
    wot = read_rows(os.path.join(shared, "engine_wot_atkinson_1p5L_prius_nhw10.csv"))
    wot_speed = [float(r["speed_rpm"]) for r in wot]
    wot_torque = [float(r["max_torque_Nm"]) for r in wot]
    torque_scale = ENGINE_MAX_TORQUE_NM / max(wot_torque)
    speed_scale = ENGINE_RATED_SPEED_RPM / SOURCE_RATED_SPEED_RPM
    flow_scale = torque_scale * speed_scale  # power ratio: keeps BSFC and g/kWh emissions
    flows = ("fuel_gps", "hc_gps", "co_gps", "nox_gps")

    speeds = sorted({float(r["speed_rpm"]) for r in src})
    torques = sorted({float(r["torque_Nm"]) for r in src})
    grid = {}
    inside = {}
    for r in src:
        key = (float(r["speed_rpm"]), float(r["torque_Nm"]))
        grid[key] = [float(r[c]) for c in flows]
        inside[key] = r["within_wot"] == "1"
    assert len(grid) == len(speeds) * len(torques), "source engine grid incomplete"

    # 1. Points above WOT are ADVISOR fill (flows held): replace them by the straight line
    #    through the two highest points within WOT at that speed, so that bilinear
    #    interpolation just below WOT does not pick up the flat fill (it would fake a BSFC
    #    below the map's own minimum).
    for s in speeds:
        inner = [t for t in torques if inside[(s, t)]]
        t0, t1 = inner[-2], inner[-1]
        for t in torques:
            if inside[(s, t)]:
                continue
            grid[(s, t)] = [max(0.0, extrapolate(t, t0, grid[(s, t0)][k], t1, grid[(s, t1)][k]))
                            for k in range(len(flows))]

    # 2. Scale to the 2.4 L engine.
    s_speeds = [s * speed_scale for s in speeds]
    s_torques = [t * torque_scale for t in torques]
    s_grid = {}
    for i, s in enumerate(speeds):
        for j, t in enumerate(torques):
            s_grid[(s_speeds[i], s_torques[j])] = [v * flow_scale for v in grid[(s, t)]]
    s_wot = [t * torque_scale for t in wot_torque]
    s_wot_speed = [s * speed_scale for s in wot_speed]

    # 3. Torque 0 row: straight line through the two lowest torque rows.
    ta, tb = s_torques[0], s_torques[1]
    for s in s_speeds:
        a, b = s_grid[(s, ta)], s_grid[(s, tb)]
        row = [extrapolate(0.0, ta, a[k], tb, b[k]) for k in range(len(flows))]
        row[0] = max(MIN_ZERO_TORQUE_FUEL_GPS, row[0])
        row[1:] = [max(0.0, v) for v in row[1:]]
        s_grid[(s, 0.0)] = row
    s_torques = [0.0] + s_torques

    # 4. Speed column at the idle speed (below the scaled map's 1125 rpm): straight line
    #    through the two lowest speed columns, same floors.
    sa, sb = s_speeds[0], s_speeds[1]
    for t in s_torques:
        a, b = s_grid[(sa, t)], s_grid[(sb, t)]
        row = [extrapolate(ENGINE_IDLE_SPEED_RPM, sa, a[k], sb, b[k]) for k in range(len(flows))]
        row[0] = max(MIN_ZERO_TORQUE_FUEL_GPS if t == 0.0 else 0.0, row[0])
        row[1:] = [max(0.0, v) for v in row[1:]]
        s_grid[(ENGINE_IDLE_SPEED_RPM, t)] = row
    idle_wot = extrapolate(ENGINE_IDLE_SPEED_RPM, s_wot_speed[0], s_wot[0], s_wot_speed[1], s_wot[1])
    s_speeds = [ENGINE_IDLE_SPEED_RPM] + s_speeds
    s_wot_speed = [ENGINE_IDLE_SPEED_RPM] + s_wot_speed
    s_wot = [idle_wot] + s_wot

    rows = []
    for s in s_speeds:
        for t in s_torques:
            rows.append([fmt(s, 7), fmt(t, 7)] + [fmt(v, 6) for v in s_grid[(s, t)]])
    write_csv(os.path.join(HERE, "engine_4b12_2p4L.csv"),
              ["speed_rpm", "torque_Nm", "fuel_gps", "hc_gps", "co_gps", "nox_gps"], rows)
    write_csv(os.path.join(HERE, "engine_4b12_2p4L_wot.csv"), ["speed_rpm", "max_torque_Nm"],
              [[fmt(s, 7), fmt(t, 7)] for s, t in zip(s_wot_speed, s_wot)])

    # Checks printed for PROVENANCE.md.
    max_power_kW = max(t * s * RPM_TO_RADPS for s, t in zip(s_wot_speed, s_wot)) / 1000.0
    best = min((3600.0 * s_grid[(s, t)][0] / (t * s * RPM_TO_RADPS / 1000.0), s, t)
               for s in s_speeds for t in s_torques
               if t > 0 and t <= interp(s, s_wot_speed, s_wot) + 1e-9)
    print("engine: torque x %.5f, speed x %.4f, flows x %.5f; WOT max %.2f N·m, max power %.2f kW; "
          "min BSFC on grid within WOT %.1f g/kWh at %.1f rpm, %.1f N·m"
          % (torque_scale, speed_scale, flow_scale, max(s_wot), max_power_kW, best[0], best[1], best[2]))


# ====================================================================================
def make_machine(shared, spec, map_file, limits_file, torque_col, max_col, regen_col, source_is_generating):
    src = read_rows(os.path.join(shared, map_file))
    lim = read_rows(os.path.join(shared, limits_file))
    lim_speed = [float(r["speed_rpm"]) for r in lim]
    lim_max = [float(r[max_col]) for r in lim]
    src_torque_max = max(lim_max)
    src_power_max = max(t * s * RPM_TO_RADPS for s, t in zip(lim_speed, lim_max))
    src_base_rpm = src_power_max / src_torque_max / RPM_TO_RADPS

    new_base_rpm = spec["rated_power_W"] / spec["rated_torque_Nm"] / RPM_TO_RADPS
    speed_scale = new_base_rpm / src_base_rpm
    torque_scale = spec["rated_torque_Nm"] / src_torque_max

    eff = {}
    for r in src:
        s, t = float(r["speed_rpm"]), float(r[torque_col])
        if source_is_generating:
            t = -t  # input (absorbed) torque is negative torque in phevsim's sign convention
        eff[(s, t)] = float(r["efficiency"])
    speeds = sorted({k[0] for k in eff})
    torques = sorted({k[1] for k in eff})
    assert len(eff) == len(speeds) * len(torques), "source machine grid incomplete"
    if source_is_generating:  # mirror the measured quadrant for motoring
        for (s, t), e in list(eff.items()):
            eff[(s, -t)] = e
        torques = sorted({k[1] for k in eff})

    # Output speed grid: the re-dimensioned source speeds below max speed, then max speed.
    out_speeds = [s * speed_scale for s in speeds if s * speed_scale < spec["max_speed_rpm"] - 1e-6]
    out_speeds.append(spec["max_speed_rpm"])
    rows = []
    peak = 0.0
    for s_out in out_speeds:
        s_src = s_out / speed_scale  # held at the source's top speed beyond it
        for t in torques:
            e = interp(s_src, speeds, [eff[(s, t)] for s in speeds])
            rows.append([fmt(s_out, 7), fmt(t * torque_scale, 7), "%.4f" % e])
    write_csv(os.path.join(HERE, spec["name"] + ".csv"), ["speed_rpm", "torque_Nm", "efficiency"], rows)

    # Limits: T_max = min(T_rated, P_rated / w); generating from the source's regen curve
    # re-dimensioned the same way, or symmetric when the source has none.
    lim_speeds = []
    s = 0.0
    while s < spec["max_speed_rpm"] - 1e-6:
        lim_speeds.append(s)
        s += LIMITS_SPEED_STEP_RPM
    lim_speeds.append(spec["max_speed_rpm"])
    if new_base_rpm not in lim_speeds:
        lim_speeds = sorted(lim_speeds + [new_base_rpm])
    if regen_col:
        regen_src = [float(r[regen_col]) for r in lim]
    lim_rows = []
    for s in lim_speeds:
        w = s * RPM_TO_RADPS
        t_max = spec["rated_torque_Nm"] if w <= 0 else min(spec["rated_torque_Nm"], spec["rated_power_W"] / w)
        if regen_col:
            s_src = s / speed_scale
            if s_src <= lim_speed[-1]:
                t_min = torque_scale * interp(s_src, lim_speed, regen_src)
            else:  # constant power beyond the source's top speed
                t_min = torque_scale * regen_src[-1] * lim_speed[-1] / s_src
        else:
            t_min = -t_max
        lim_rows.append([fmt(s, 7), fmt(t_max, 7), fmt(t_min, 7)])
    write_csv(os.path.join(HERE, spec["name"] + "_limits.csv"),
              ["speed_rpm", "max_torque_Nm", "min_torque_Nm"], lim_rows)
    top_src = speeds[-1] * speed_scale
    print("%s: source %.1f N·m / %.2f kW, base %.0f rpm -> %.1f N·m / %.1f kW, base %.0f rpm; "
          "speed x %.5f, torque x %.5f; map torque %.2f..%.2f N·m; source speeds end at %.0f rpm%s"
          % (spec["name"], src_torque_max, src_power_max / 1e3, src_base_rpm, spec["rated_torque_Nm"],
             spec["rated_power_W"] / 1e3, new_base_rpm, speed_scale, torque_scale, torques[0] * torque_scale,
             torques[-1] * torque_scale, top_src,
             "" if top_src >= spec["max_speed_rpm"] else " (efficiency held from there to %.0f rpm)"
             % spec["max_speed_rpm"]))


def main():
    shared = sys.argv[1] if len(sys.argv) > 1 else DEFAULT_SHARED
    if not os.path.isdir(shared):
        sys.exit("make_maps.py: shared data folder not found: %s" % shared)
    make_engine(shared)
    for spec in (FRONT_MOTOR, REAR_MOTOR):
        make_machine(shared, spec, "motor_map_pm49_honda.csv", "motor_limits_pm49_honda.csv", "torque_Nm",
                     "max_motor_torque_Nm", "max_regen_torque_Nm", source_is_generating=False)
    make_machine(shared, GENERATOR, "generator_map_pm63.csv", "generator_limits_pm63.csv", "input_torque_Nm",
                 "max_input_torque_Nm", None, source_is_generating=True)


if __name__ == "__main__":
    main()
