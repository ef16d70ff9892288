#!/usr/bin/env python3
"""Figure of `headwarp evaluate-motion DIR`: angular speed, acceleration and jerk
distributions of every system against natural motion, plus beat consistency.

Usage: plot_kinematics.py DIR   (reads DIR/kinematics.csv and DIR/summary.json,
writes DIR/kinematics.png)."""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(out_dir):
    values = {}
    with open(os.path.join(out_dir, "kinematics.csv")) as f:
        for row in csv.DictReader(f):
            values.setdefault(row["measure"], {}).setdefault(row["system"], []).append(
                float(row["value"]))
    with open(os.path.join(out_dir, "summary.json")) as f:
        summary = json.load(f)
    systems = list(summary["systems"].keys())
    colours = {"natural": "black", "template": "tab:blue", "framewise": "tab:red"}
    measures = [("speed_deg_s", "angular speed (deg/s)"),
                ("acceleration_deg_s2", "angular acceleration (deg/s$^2$)"),
                ("jerk_deg_s3", "angular jerk (deg/s$^3$)")]
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.2))
    for ax, (key, label) in zip(axes, measures):
        allv = np.concatenate([np.asarray(values[key][s]) for s in systems])
        hi = np.quantile(allv, 0.995)
        lo = max(np.quantile(allv[allv > 0], 0.005), hi * 1e-4) if np.any(allv > 0) else 1e-6
        bins = np.logspace(np.log10(lo), np.log10(hi), 50)
        for s in systems:
            v = np.asarray(values[key][s])
            w1 = summary["systems"][s][key]["wasserstein_vs_natural"]
            lab = s if s == "natural" else f"{s} (W1 {w1:.3g})"
            ax.hist(np.clip(v, lo, hi), bins=bins, density=True, histtype="step", lw=1.6,
                    color=colours.get(s), label=lab)
        ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("density")
        ax.legend(fontsize=8)
    ax = axes[3]
    bc = [summary["systems"][s]["beat_consistency"] for s in systems]
    ax.bar(systems, bc, color=[colours.get(s) for s in systems])
    for i, b in enumerate(bc):
        ax.text(i, b + 0.01, f"{b:.3f}", ha="center")
    ax.set_ylim(0, 1)
    ax.set_ylabel("beat consistency (sigma 0.3 s)")
    fig.suptitle(f"Head kinematics at {summary['analysis_rate_hz']:g} Hz on SO(3), "
                 f"{summary['audio_seconds']:.0f} s of speech")
    fig.tight_layout()
    path = os.path.join(out_dir, "kinematics.png")
    fig.savefig(path, dpi=110)
    print("wrote", path)


if __name__ == "__main__":
    main(sys.argv[1])
