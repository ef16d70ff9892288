#!/usr/bin/env bash
# The rigged avatar's cost against the mannequin's, whole-process with /usr/bin/time -v:
# render-compare on the same one-minute story (the quickstart's espeak-ng story, cut to 60 s)
# with scenes/default.json and with scenes/avatar.json, the two interleaved RUNS times
# (mannequin, avatar, mannequin, avatar, ...) so that both see the same load of a shared
# host. The figure is CPU time (user + system), which the other processes on the host
# disturb far less than wall time: the ratio of the medians, and of each interleaved pair.
# Target (issue 21): avatar <= 1.5x the mannequin.
#
#   RUNS=N bench/avatar_vs_mannequin.sh BUILD_DIR [WORK_DIR]   (default 2 pairs)
# Needs ../shared/data/avatar_quaternius_male (scenes/avatar.json points there).
set -euo pipefail
build=$(cd "${1:?usage: avatar_vs_mannequin.sh BUILD_DIR [WORK_DIR]}" && pwd)
work=${2:-$(mktemp -d)}
here="$(cd "$(dirname "$0")/.." && pwd)"
rc="$build/cli/render-compare"
mkdir -p "$work"
cd "$work"
espeak-ng -s 150 -f "$here/examples/story.txt" -w story_full.wav
sox story_full.wav story60.wav trim 0 60
cpu_s() { awk -F': ' '/User time/ {u = $2} /System time/ {s = $2} END {print u + s}' "$1"; }
wall_s() { awk -F': ' '/Elapsed \(wall clock\)/ {n = split($2, p, ":"); s = 0;
  for (i = 1; i <= n; i++) s = s * 60 + p[i]; print s}' "$1"; }

runs=${RUNS:-2}
man=()
ava=()
for r in $(seq "$runs"); do
  for scene in default avatar; do
    rm -rf "out_$scene"
    /usr/bin/time -v "$rc" story60.wav --scene "$here/scenes/$scene.json" --out "out_$scene" \
      --force 2> "time_$scene.txt" || { cat "time_$scene.txt"; exit 1; }
    c=$(cpu_s "time_$scene.txt")
    echo "run $r $scene: CPU $c s, wall $(wall_s "time_$scene.txt") s"
    if [ "$scene" = default ]; then man+=("$c"); else ava+=("$c"); fi
  done
  echo "pair $r: avatar / mannequin CPU = $(awk "BEGIN {printf \"%.2f\", ${ava[-1]} / ${man[-1]}}")x"
done
median() { printf '%s\n' "$@" | sort -n | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
m=$(median "${man[@]}")
a=$(median "${ava[@]}")
echo "median CPU over $runs pairs: mannequin $m s, avatar $a s: avatar / mannequin = $(awk "BEGIN {printf \"%.2f\", $a / $m}")x (target <= 1.5x)"
