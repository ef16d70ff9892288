#!/usr/bin/env python3
"""Draw one file's waveform, F0 and energy from `headwarp features` output.

    headwarp features story.wav -o story_features.csv
    scripts/plot_features.py story.wav story_features.csv -o story_features.png

Panels: waveform (decoded to 16 kHz mono with the ffmpeg CLI), F0 (f0_hz on voiced frames and
the interpolated modelling channel exp(log_f0_interp)), log-energy with its 13-frame
smoothing, and loudness with its smoothing. Needs python3-numpy, python3-matplotlib, ffmpeg.
"""
import argparse
import csv
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_features(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{path}: no frames")
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}


def decode(path, rate=16000):
    raw = subprocess.run(
        ["ffmpeg", "-v", "error", "-i", path, "-ac", "1", "-ar", str(rate), "-f", "f32le", "-"],
        check=True, stdout=subprocess.PIPE).stdout
    return np.frombuffer(raw, dtype=np.float32), rate


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("audio")
    ap.add_argument("features")
    ap.add_argument("-o", "--output", required=True, help="PNG to write")
    args = ap.parse_args()
    feats = read_features(args.features)
    x, rate = decode(args.audio)
    t = feats["time_s"]
    fig, ax = plt.subplots(4, 1, figsize=(12, 9), sharex=True)
    ax[0].plot(np.arange(len(x)) / rate, x, lw=0.4, color="k")
    ax[0].set_ylabel("waveform")
    voiced = feats["f0_hz"] > 0
    ax[1].plot(t, np.exp(feats["log_f0_interp"]), color="0.7", lw=1, label="exp(log_f0_interp)")
    ax[1].plot(t[voiced], feats["f0_hz"][voiced], ".", ms=2.5, color="C0", label="f0_hz (voiced)")
    ax[1].set_ylabel("F0 (Hz)")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[2].plot(t, feats["log_energy"], lw=0.8, label="log_energy")
    ax[2].plot(t, feats["log_energy_smooth"], lw=1.5, label="log_energy_smooth")
    ax[2].set_ylabel("ln energy")
    ax[2].legend(loc="upper right", fontsize=8)
    ax[3].plot(t, feats["loudness"], lw=0.8, label="loudness")
    ax[3].plot(t, feats["loudness_smooth"], lw=1.5, label="loudness_smooth")
    ax[3].set_ylabel("loudness")
    ax[3].set_xlabel("time (s)")
    ax[3].legend(loc="upper right", fontsize=8)
    fig.suptitle(args.audio)
    fig.tight_layout()
    fig.savefig(args.output + ".part.png", dpi=110)
    import os
    os.replace(args.output + ".part.png", args.output)


if __name__ == "__main__":
    main()
