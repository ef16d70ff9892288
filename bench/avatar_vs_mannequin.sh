#!/usr/bin/env bash
# The rigged avatar's cost against the mannequin's, whole-process with /usr/bin/time -v:
# render-compare on the same story (the quickstart's espeak-ng story, cut to STORY_S seconds)
# with scenes/default.json and with scenes/avatar.json, the two interleaved RUNS times
# (mannequin, avatar, mannequin, avatar, ...) so that both see the same load of a shared
# host. The figure is CPU time (user + system), which the other processes on the host
# disturb far less than wall time: the ratio of the medians, and of each interleaved pair.
# Target (docs/performance.md): a one-minute story with the avatar <= 1.5x the mannequin.
#
#   [STORY_S=15] [RUNS=2] bench/avatar_vs_mannequin.sh BUILD_DIR [WORK_DIR]
# STORY_S=15 (the default) takes about 10 minutes on a loaded 2-core host; STORY_S=60 is the
# one-minute figure (about 45 minutes a pair there). The frame cost alone, interleaved within
# one process: build/<dir>/bench/render_bench --benchmark_filter=AvatarOverMannequin.
# Needs ../shared/data/avatar_quaternius_male (scenes/avatar.json points there).
set -euo pipefail
build=$(cd "${1:?usage: avatar_vs_mannequin.sh BUILD_DIR [WORK_DIR]}" && pwd)
work=${2:-$(mktemp -d)}
here="$(cd "$(dirname "$0")/.." && pwd)"
# shellcheck source=bench/time_v.sh
source "$here/bench/time_v.sh"
rc="$build/cli/render-compare"
story_s=${STORY_S:-15}
runs=${RUNS:-2}
mkdir -p "$work"
cd "$work"
espeak-ng -s 150 -f "$here/examples/story.txt" -w story_full.wav
sox story_full.wav story.wav trim 0 "$story_s"

man=()
ava=()
for r in $(seq "$runs"); do
  for scene in default avatar; do
    rm -rf "out_$scene"
    /usr/bin/time -v "$rc" story.wav --scene "$here/scenes/$scene.json" --out "out_$scene" \
      --force 2> "time_$scene.txt" || { cat "time_$scene.txt"; exit 1; }
    c=$(cpu_s "time_$scene.txt")
    echo "run $r $scene: CPU $c s, wall $(wall_s "time_$scene.txt") s, peak RSS $(( $(peak_kb "time_$scene.txt") / 1024 )) MiB"
    if [ "$scene" = default ]; then man+=("$c"); else ava+=("$c"); fi
  done
  echo "pair $r: avatar / mannequin CPU = $(awk "BEGIN {printf \"%.2f\", ${ava[-1]} / ${man[-1]}}")x"
done
m=$(median "${man[@]}")
a=$(median "${ava[@]}")
echo "${story_s} s story, median CPU over $runs pairs: mannequin $m s, avatar $a s: avatar / mannequin = $(awk "BEGIN {printf \"%.2f\", $a / $m}")x (target <= 1.5x)"
