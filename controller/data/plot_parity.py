#!/usr/bin/python3
"""Parity plot of the EV-mode SOC forecaster (like the paper's Figure 4).

usage: plot_parity.py PREDICTIONS.csv OUT.png

PREDICTIONS.csv is written by `phevsim predictor train` (columns split, cycle, segment,
start_soc_pct, simulated_end_soc_pct, predicted_end_soc_pct). Two panels: a) training
rows (train + validation), b) test rows (held-out cycles), predicted vs simulated end
SOC with the 1:1 line, R^2 and MAE in each panel. Exit status 3 when matplotlib is
missing, 2 on bad arguments or input.
"""
import csv
import sys


def r2_mae(sim, pred):
    n = len(sim)
    if n < 2:
        return float("nan"), float("nan")
    mean = sum(sim) / n
    ss_tot = sum((s - mean) ** 2 for s in sim)
    ss_res = sum((p - s) ** 2 for s, p in zip(sim, pred))
    mae = sum(abs(p - s) for s, p in zip(sim, pred)) / n
    return (1 - ss_res / ss_tot if ss_tot > 0 else float("nan")), mae


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        print(f"plot_parity.py: matplotlib is not available ({e})", file=sys.stderr)
        return 3
    panels = {"train": ([], []), "test": ([], [])}
    with open(sys.argv[1], newline="") as f:
        for row in csv.DictReader(f):
            key = "test" if row["split"] == "test" else "train"
            panels[key][0].append(float(row["simulated_end_soc_pct"]))
            panels[key][1].append(float(row["predicted_end_soc_pct"]))
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2))
    titles = {"train": "a) training data (train + validation)", "test": "b) test data (held-out cycles)"}
    for ax, key in zip(axes, ("train", "test")):
        sim, pred = panels[key]
        r2, mae = r2_mae(sim, pred)
        ax.scatter(sim, pred, s=3, alpha=0.35, color="tab:blue" if key == "train" else "tab:orange", lw=0)
        lo = min(sim + pred + [0.0])
        hi = max(sim + pred + [100.0])
        ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="1:1")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        ax.set_xlabel("simulated end SOC, EV mode (%)")
        ax.set_ylabel("predicted end SOC (%)")
        ax.set_title(titles[key])
        ax.text(0.04, 0.95, f"R² = {r2:.4f}\nMAE = {mae:.3f} SOC points\nn = {len(sim)}", transform=ax.transAxes,
                va="top", bbox=dict(facecolor="white", alpha=0.8, lw=0))
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
