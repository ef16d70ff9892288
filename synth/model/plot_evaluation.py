#!/usr/bin/env python3
"""Figures for `headwarp evaluate`: Fig. 3 (distributions of template frequency and amplitude,
natural against each synthetic system, per angle) and Table 1 (state confusion matrix).

Usage: plot_evaluation.py DIR   (reads DIR/templates.csv, DIR/confusion_*.csv; writes PNGs)
Figures are written atomically (name.part.png, then rename)."""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ANGLES = ["pitch", "yaw", "roll"]
STATES = ["slow", "medium", "fast"]


def save(fig, path):
    part = path + ".part.png"
    fig.savefig(part, dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(part, path)


def main(out_dir):
    rows = list(csv.DictReader(open(os.path.join(out_dir, "templates.csv"))))
    systems = []
    for r in rows:
        if r["system"] not in systems:
            systems.append(r["system"])
    for measure, label, fname, logx in [
        ("frequency_hz", "template frequency (Hz)", "fig3_frequency.png", True),
        ("amplitude_deg", "template amplitude (deg)", "fig3_amplitude.png", True),
    ]:
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
        for ax, angle in zip(axes, ANGLES):
            values = {s: np.array([float(r[measure]) for r in rows
                                   if r["system"] == s and r["angle"] == angle])
                      for s in systems}
            allv = np.concatenate([v for v in values.values() if len(v)]) if values else []
            if len(allv) == 0:
                continue
            lo, hi = max(np.min(allv), 1e-3), np.max(allv)
            bins = np.geomspace(lo, hi, 31) if logx else np.linspace(lo, hi, 31)
            for s in systems:
                if len(values[s]):
                    ax.hist(values[s], bins=bins, density=True, histtype="step", lw=1.6,
                            label=f"{s} (n={len(values[s])})")
            if logx:
                ax.set_xscale("log")
            ax.set_title(angle)
            ax.set_xlabel(label)
        axes[0].set_ylabel("density")
        axes[-1].legend(fontsize=8)
        save(fig, os.path.join(out_dir, fname))

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, name in zip(axes, ["most_likely", "sampled"]):
        path = os.path.join(out_dir, f"confusion_{name}.csv")
        crow = list(csv.DictReader(open(path)))
        m = np.array([[int(r[f"pred_{s}"]) for s in STATES] for r in crow], dtype=float)
        norm = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
        ax.imshow(norm, vmin=0, vmax=1, cmap="Blues")
        for i in range(3):
            for j in range(3):
                ax.text(j, i, f"{int(m[i, j])}\n{100 * norm[i, j]:.0f}%", ha="center",
                        va="center", color="black" if norm[i, j] < 0.6 else "white", fontsize=9)
        ax.set_xticks(range(3), STATES)
        ax.set_yticks(range(3), STATES)
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
        recalls = np.diag(norm)
        ax.set_title(f"{name.replace('_', ' ')}: balanced {100 * recalls.mean():.0f}%")
    save(fig, os.path.join(out_dir, "table1_confusion.png"))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: plot_evaluation.py DIR")
    main(sys.argv[1])
