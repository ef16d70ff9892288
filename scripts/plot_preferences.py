#!/usr/bin/env python3
"""Preference figure in the style of Fig. 4 of Braude, Shimodaira & Ben Youssef.

One horizontal bar per pairing: the blue part is the share of judgements preferring the method
named on the left, the red part the method named on the right (ties, when a study allows them,
grey in the middle). The black whisker is the Wilson 95 % interval of the boundary between blue
and red; the p-value is the exact two-sided binomial test (ties excluded). Input: the
summary.json that `headwarp analyze` writes.

    python3 scripts/plot_preferences.py OUT/summary.json -o OUT/preferences.png
"""
import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

BLUE = "#3b6fb6"
RED = "#c8403a"
GREY = "#b0b0b0"


def format_p(p):
    if p is None:
        return ""
    if p < 0.001:
        return "p < .001"
    return "p = " + ("%.3f" % p).lstrip("0")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", help="summary.json from headwarp analyze")
    ap.add_argument("-o", "--output", required=True, help="PNG to write")
    ap.add_argument("--title", default=None)
    args = ap.parse_args()
    with open(args.summary, encoding="utf-8") as f:
        summary = json.load(f)
    pairings = summary.get("pairings", [])
    if not pairings:
        print("plot_preferences: no pairings in " + args.summary, file=sys.stderr)
        return 2
    fig, ax = plt.subplots(figsize=(8, 0.9 + 0.7 * len(pairings)), dpi=150)
    for row, p in enumerate(reversed(pairings)):
        a, b, t = p["wins_a"], p["wins_b"], p["ties"]
        total = a + b + t
        y = row
        if total == 0:
            ax.barh(y, 1.0, color=GREY, height=0.6)
            continue
        fa, ft, fb = a / total, t / total, b / total
        ax.barh(y, fa, color=BLUE, height=0.6)
        ax.barh(y, ft, left=fa, color=GREY, height=0.6)
        ax.barh(y, fb, left=fa + ft, color=RED, height=0.6)
        if a:
            ax.text(fa / 2, y, "%d%%" % round(100 * fa), ha="center", va="center",
                    color="white", fontsize=9)
        if b:
            ax.text(fa + ft + fb / 2, y, "%d%%" % round(100 * fb), ha="center", va="center",
                    color="white", fontsize=9)
        if a + b > 0 and t == 0:
            lo, hi = p["wilson_95"]
            ax.errorbar(fa, y, xerr=[[fa - lo], [hi - fa]], fmt="none", ecolor="black",
                        capsize=3, lw=1)
        ax.text(-0.02, y, p["label_a"], ha="right", va="center", fontsize=10)
        ax.text(1.02, y, p["label_b"], ha="left", va="center", fontsize=10)
        ax.text(1.0, y + 0.42, "n = %d, %s" % (a + b, format_p(p.get("p_value"))),
                ha="right", va="center", fontsize=7, color="#444")
    ax.axvline(0.5, color="black", lw=0.6, ls=":")
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.6, len(pairings) - 0.3)
    ax.set_yticks([])
    ax.set_xticks([0, 0.25, 0.5, 0.75, 1.0])
    ax.set_xticklabels(["0", "25", "50", "75", "100"])
    ax.set_xlabel("preference (%)")
    ax.set_title(args.title or "Preference of types of motion (%s)" % summary.get("study", ""))
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    fig.tight_layout()
    fig.subplots_adjust(left=0.2, right=0.8)
    fig.savefig(args.output, format="png")  # the output may be name.png.part
    return 0


if __name__ == "__main__":
    sys.exit(main())
