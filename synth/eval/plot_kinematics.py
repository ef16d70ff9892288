#!/usr/bin/env python3
"""Figure of `headwarp evaluate` (synth/eval/systems.h): every system against natural motion.

Top row: angular speed, acceleration and jerk distributions (on SO(3)), and jerk per unit
speed (median jerk / median speed). Bottom row: template frequency and amplitude
distributions (all angles), beat consistency with the audio onsets, and the Jensen-Shannon
divergence of each measure from natural motion.

Usage: plot_kinematics.py DIR   (reads DIR/samples.csv and DIR/systems.json, writes
DIR/kinematics.png atomically)."""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLOURS = {"natural": "black", "template": "tab:blue", "framewise": "tab:red",
           "le2012": "tab:orange", "framewise_gv": "tab:green",
           "template_adapted": "tab:purple"}
MEASURES = [("speed_deg_s", "angular speed (deg/s)"),
            ("acceleration_deg_s2", "angular acceleration (deg/s$^2$)"),
            ("jerk_deg_s3", "angular jerk (deg/s$^3$)"),
            ("template_frequency_hz", "template frequency (Hz)"),
            ("template_amplitude_deg", "template amplitude (deg)")]


def log_hist(ax, values, systems, summary, key, label):
    present = [s for s in systems if len(values.get(key, {}).get(s, []))]
    if not present:
        ax.set_axis_off()
        return
    allv = np.concatenate([np.asarray(values[key][s]) for s in present])
    pos = allv[allv > 0]
    hi = np.quantile(allv, 0.995)
    lo = max(np.quantile(pos, 0.005), hi * 1e-4) if len(pos) else 1e-6
    bins = np.logspace(np.log10(lo), np.log10(max(hi, lo * 10)), 50)
    for s in present:
        v = np.asarray(values[key][s])
        js = summary["systems"][s][key]["js_bits_vs_natural"]
        lab = s if s == "natural" or js is None else f"{s} (JS {js:.2f})"
        # Bins of equal width in log x: the fraction per bin is the density of log x.
        ax.hist(np.clip(v, lo, hi), bins=bins, weights=np.full(len(v), 1.0 / len(v)),
                histtype="step", lw=1.6, color=COLOURS.get(s), label=lab)
    ax.set_xscale("log")
    ax.set_xlabel(label)
    ax.set_ylabel("fraction per bin (log-spaced)")
    ax.legend(fontsize=8)


def bars(ax, systems, heights, ylabel, fmt):
    x = np.arange(len(systems))
    h = [np.nan if v is None else v for v in heights]
    ax.bar(x, h, color=[COLOURS.get(s, "grey") for s in systems])
    for i, v in enumerate(h):
        if np.isfinite(v):
            ax.text(i, v, fmt.format(v), ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x, systems)
    ax.set_ylabel(ylabel)


def main(out_dir):
    values = {}
    with open(os.path.join(out_dir, "samples.csv")) as f:
        for row in csv.DictReader(f):
            values.setdefault(row["measure"], {}).setdefault(row["system"], []).append(
                float(row["value"]))
    with open(os.path.join(out_dir, "systems.json")) as f:
        summary = json.load(f)
    systems = summary["system_order"]
    fig, axes = plt.subplots(2, 4, figsize=(19, 8))
    for ax, (key, label) in zip(list(axes[0, :3]) + list(axes[1, :2]), MEASURES):
        log_hist(ax, values, systems, summary, key, label)
    bars(axes[0, 3], systems, [summary["systems"][s]["jerk_per_speed_s2"] for s in systems],
         "median jerk / median speed (1/s$^2$)", "{:.0f}")
    axes[0, 3].set_title("jerk per unit speed")
    bars(axes[1, 2], systems, [summary["systems"][s]["beat_consistency"] for s in systems],
         "beat consistency (sigma 0.3 s)", "{:.3f}")
    axes[1, 2].set_ylim(0, 1.05)
    ax = axes[1, 3]
    others = [s for s in systems if s != "natural"]
    width = 0.8 / max(len(others), 1)
    names = ["speed", "accel.", "jerk", "tpl freq.", "tpl ampl."]
    for i, s in enumerate(others):
        js = [summary["systems"][s][k]["js_bits_vs_natural"] for k, _ in MEASURES]
        js = [np.nan if v is None else v for v in js]
        ax.bar(np.arange(len(names)) + (i - (len(others) - 1) / 2) * width, js, width,
               color=COLOURS.get(s, "grey"), label=s)
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylabel("Jensen-Shannon divergence from natural (bits)")
    ax.legend(fontsize=8)
    fig.suptitle(f"Held-out clips, {summary['audio_seconds']:.0f} s of speech: head kinematics "
                 f"on SO(3) at {summary['analysis_rate_hz']:g} Hz, template statistics, beats")
    fig.tight_layout()
    path = os.path.join(out_dir, "kinematics.png")
    part = path + ".part.png"
    fig.savefig(part, dpi=100)
    os.replace(part, path)
    print("wrote", path)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: plot_kinematics.py DIR")
    main(sys.argv[1])
