#!/usr/bin/env bash
# render-compare peak memory against story length (target: an hour-long story works with a
# peak RSS below 1 GB). One run, three 48 kHz stories made from the example story (espeak-ng,
# resampled with sox and repeated): one minute, ten minutes rendering the last minute
# (--start-s 540) and an hour rendering the last minute (--start-s 3540). Decoding,
# features and synthesis run over the whole story every time; only the rendered minute is
# the same, so the differences are what grows with the story. Then `headwarp features` on
# the hour at 16 kHz (the feature extractor alone). Prints peak RSS (MiB, from
# /usr/bin/time -v) and wall time of each, and the command's own stage report.
#
#   nice -n 10 bench/render_compare_memory.sh BUILD_DIR [WORK_DIR]
#
# WORK_DIR (default: a new temporary folder) gets about 0.6 GB of WAV files and the videos;
# it is left in place (delete it when done). Nothing is written to the source tree.
set -euo pipefail
build=${1:?usage: render_compare_memory.sh BUILD_DIR [WORK_DIR]}
build="$(cd "$build" && pwd)"
work=${2:-$(mktemp -d)}
here="$(cd "$(dirname "$0")/.." && pwd)"
rc="$build/cli/render-compare"
hw="$build/cli/headwarp"
mkdir -p "$work"
cd "$work"
echo "work folder: $work"

peak_mib() { awk -F: '/Maximum resident set size/ {gsub(/ /, "", $2); printf "%.0f", $2 / 1024}' "$1"; }
# shellcheck source=bench/time_v.sh
source "$here/bench/time_v.sh"

# 48 kHz stories: the worst common case for the original audio (an hour is 691 MB as float).
[ -f story48.wav ] || {
  espeak-ng -s 150 -f "$here/examples/story.txt" -w story_full.wav
  sox story_full.wav -r 48000 story48.wav rate
}
[ -f story_60s.wav ] || sox story48.wav story_60s.wav trim 0 60
[ -f story_600s.wav ] || sox story48.wav story_600s.wav repeat 8 trim 0 600
[ -f story_3600s.wav ] || sox story48.wav story_3600s.wav repeat 47 trim 0 3600
[ -f story_3600s_16k.wav ] || sox story_3600s.wav -r 16000 story_3600s_16k.wav rate

run() {  # run NAME START_S
  local name=$1 start=$2
  rm -rf "out_$name"
  /usr/bin/time -v "$rc" "story_$name.wav" --start-s "$start" --out "out_$name" --force \
    2> "time_$name.txt" || { cat "time_$name.txt"; exit 1; }
  echo "$name story (--start-s $start): peak RSS $(peak_mib "time_$name.txt") MiB," \
       "wall $(wall_s "time_$name.txt") s"
  grep "render-compare:" "time_$name.txt" | sed 's/^/  /' || true
}

echo "== render-compare, 48 kHz stories, default settings (template vs framewise, 640x720)"
run 60s 0
run 600s 540
run 3600s 3540

echo "== headwarp features on the hour at 16 kHz (the extractor alone)"
/usr/bin/time -v "$hw" features story_3600s_16k.wav -o features_3600s.csv 2> time_features.txt ||
  { cat time_features.txt; exit 1; }
echo "features of an hour: peak RSS $(peak_mib time_features.txt) MiB," \
     "wall $(wall_s time_features.txt) s"
