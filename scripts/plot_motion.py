#!/usr/bin/env python3
"""Figures of `headwarp analyze-motion` output (paper Fig. 1 and Fig. 2).

usage: python3 scripts/plot_motion.py DIR [--out DIR]

Reads DIR/segments.csv, DIR/normalised_segments.csv and DIR/summary.json and writes
  frequency.png  - template-frequency histograms per angle and pooled (log axis), with the
                   fitted state thresholds and Hadar's bands (Fig. 2);
  amplitude.png  - amplitude histograms per angle (degrees);
  segments.png   - normalised segments (duration 1, amplitude 1, rising ones inverted) with
                   the three template shapes (Fig. 1).
Needs Debian's python3-matplotlib and python3-numpy (run with /usr/bin/python3 if another
python is first on PATH).
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ANGLES = ["pitch", "yaw", "roll"]


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def shape_profile(name, u):
    if name == "quarter_cosine":
        return 1 - np.cos(0.5 * np.pi * u)
    if name == "half_cosine":
        return 0.5 * (1 - np.cos(np.pi * u))
    return u**3 * (10 - 15 * u + 6 * u * u)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--out", default=None, help="output directory (default: DIR)")
    args = ap.parse_args()
    out = args.out or args.dir
    os.makedirs(out, exist_ok=True)
    summary = json.load(open(os.path.join(args.dir, "summary.json")))
    seg = [r for r in read_csv(os.path.join(args.dir, "segments.csv")) if r["boundary"] == "0"]
    if not seg:
        sys.exit("no non-boundary segments in " + args.dir)
    per = {a: [r for r in seg if r["angle"] == a] for a in ANGLES}

    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6), sharey=False)
    bins = np.logspace(math.log10(0.05), math.log10(20), 40)
    groups = [(a, per[a], summary["angles"][i]) for i, a in enumerate(ANGLES)]
    groups.append(("all", seg, summary["pooled"]))
    for ax, (name, rows, s) in zip(axes, groups):
        f = np.array([float(r["frequency_hz"]) for r in rows])
        ax.hist(f, bins=bins, color="#4477aa")
        ax.set_xscale("log")
        ax.set_title(f"{name} ({len(f)} segments)")
        ax.set_xlabel(f"template frequency {summary['frequency_definition']} (Hz)")
        for t in s.get("thresholds_fitted_hz") or []:
            ax.axvline(t, color="#cc3311", lw=1.5, label="fitted")
        for t in s["thresholds_hadar_hz"]:
            ax.axvline(t, color="#228833", lw=1.5, ls="--", label="Hadar")
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    axes[0].set_ylabel("segments")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "frequency.png"), dpi=110)

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    for ax, a in zip(axes, ANGLES):
        amp = np.array([float(r["amplitude_deg"]) for r in per[a]])
        ax.hist(amp, bins=np.linspace(0, max(1.0, np.percentile(amp, 99) if len(amp) else 1), 40), color="#ee7733")
        ax.set_title(a)
        ax.set_xlabel("amplitude (degrees)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "amplitude.png"), dpi=110)

    norm = read_csv(os.path.join(args.dir, "normalised_segments.csv"))
    u = np.linspace(0, 1, 21)
    fig, ax = plt.subplots(figsize=(5, 4))
    for r in norm[:300]:
        ax.plot(u, [float(r[f"u{k}"]) for k in range(21)], color="0.6", lw=0.4)
    for name, color in [("quarter_cosine", "#cc3311"), ("half_cosine", "#0077bb"), ("minimum_jerk", "#009988")]:
        fit = summary["pooled"]["fits"][name]
        ax.plot(u, 1 - shape_profile(name, u), color=color, lw=2.5,
                label=f"{name} (rms {fit['normalised_rms']:.3f})")
    ax.set_xlabel("normalised time")
    ax.set_ylabel("normalised angle")
    ax.set_ylim(-0.3, 1.3)
    ax.legend(fontsize=8)
    ax.set_title("segments (duration 1, amplitude 1), Fig. 1")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "segments.png"), dpi=110)
    print("wrote", ", ".join(os.path.join(out, n) for n in ["frequency.png", "amplitude.png", "segments.png"]))


if __name__ == "__main__":
    main()
