#!/usr/bin/env bash
# render-compare speed and memory, whole-process with /usr/bin/time -v:
#  1. a one-minute story, default settings (template vs framewise: two single videos and both
#     side-by-side orders): wall time over the audio duration (target <= 1.0x real time), the
#     share of each stage (from the command's own report), peak RSS;
#  2. the encoding floor measured in the same run: the ffmpeg command line encoding the same
#     frames (decoded back from our files to raw yuv420p first, not timed) with the same
#     settings (libx264 superfast, CRF 18, 1 thread per file, the four files at once);
#  3. peak RSS for a ten-minute story (flat memory: frames stream from curve to encoder).
#
#   RUNS=N bench/render_compare_timing.sh BUILD_DIR [WORK_DIR]   (the minute N times; default 3)
set -euo pipefail
build=$(cd "${1:?usage: render_compare_timing.sh BUILD_DIR [WORK_DIR]}" && pwd)
work=${2:-$(mktemp -d)}
here="$(cd "$(dirname "$0")/.." && pwd)"
rc="$build/cli/render-compare"
mkdir -p "$work"
cd "$work"

# The example story of the quickstart, cut to exactly 60 s.
espeak-ng -s 150 -f "$here/examples/story.txt" -w story_full.wav
sox story_full.wav story60.wav trim 0 60
# shellcheck source=bench/time_v.sh
source "$here/bench/time_v.sh"

# This machine's parallel capacity: one CPU loop alone, then two at once. The host's two
# cores are shared: the same work took from 1.0 to 1.9 cores' worth on different days, and
# it changes within minutes, so it is measured before and after the one-minute story.
capacity() {
  loop() { awk 'BEGIN { for (i = 0; i < 1.2e8; i++) s += i; print s > "/dev/null" }'; }
  local t1 t2
  t1=$( { /usr/bin/time -f %e bash -c "$(declare -f loop); loop"; } 2>&1 )
  t2=$( { /usr/bin/time -f %e bash -c "$(declare -f loop); loop & loop; wait"; } 2>&1 )
  echo "capacity $1: one loop $t1 s, two at once $t2 s: $(awk "BEGIN {printf \"%.2f\", 2 * $t1 / $t2}") cores' worth"
}

# The minute runs RUNS times (default 3), the capacity probe before each and after the last:
# one run alone says little on a host whose speed drifts by a quarter between runs.
runs=${RUNS:-3}
echo "== one-minute story, default settings, $runs runs"
walls=()
for r in $(seq "$runs"); do
  capacity "before run $r"
  rm -rf out60
  /usr/bin/time -v "$rc" story60.wav --out out60 --force 2> time60.txt || { cat time60.txt; exit 1; }
  grep "render-compare:" time60.txt || true
  w=$(wall_s time60.txt)
  walls+=("$w")
  echo "run $r: wall $w s for 60 s of audio = $(awk "BEGIN {printf \"%.2f\", $w / 60}")x real time; CPU $(cpu_s time60.txt) s; peak RSS $(( $(peak_kb time60.txt) / 1024 )) MiB"
done
capacity after
read -r wmin median wmax < <(printf '%s\n' "${walls[@]}" | sort -n |
  awk '{a[NR] = $1} END {print a[1], a[int((NR + 1) / 2)], a[NR]}')
echo "one minute, $runs runs: wall min $wmin s, max $wmax s, median $median s = $(awk "BEGIN {printf \"%.2f\", $median / 60}")x real time"

echo "== encoding floor: the ffmpeg CLI on the same frames, same settings, four files at once"
files="template framewise template_vs_framewise framewise_vs_template"
for f in $files; do
  ffmpeg -v error -y -i "out60/segment_000/$f.mp4" -f rawvideo -pix_fmt yuv420p "$f.yuv"
done
encode_all() {
  for f in $files; do
    size=$(ffprobe -v error -select_streams v:0 -show_entries stream=width,height \
           -of csv=s=x:p=0 "out60/segment_000/$f.mp4")
    ffmpeg -v error -y -f rawvideo -pix_fmt yuv420p -s "$size" -r 25 -i "$f.yuv" \
           -c:v libx264 -preset superfast -crf 18 -threads 1 -an "$f.floor.mp4" &
  done
  wait
}
/usr/bin/time -v bash -c "files='$files'; $(declare -f encode_all); encode_all" 2> floor.txt
echo "encoding floor: wall $(wall_s floor.txt) s, CPU $(cpu_s floor.txt) s"
echo "render-compare (median run) over the floor: $(awk "BEGIN {printf \"%.2f\", $median / $(wall_s floor.txt)}")x the wall time"
rm -f ./*.yuv

echo "== ten-minute story (peak memory), 320x360 to keep the run short"
sox story60.wav story60.wav story60.wav story60.wav story60.wav story60.wav story60.wav \
    story60.wav story60.wav story60.wav story600.wav
rm -rf out600
/usr/bin/time -v "$rc" story600.wav --out out600 --size 320x360 --force 2> time600.txt ||
  { cat time600.txt; exit 1; }
grep "render-compare:" time600.txt || true
echo "ten minutes: wall $(wall_s time600.txt) s; peak RSS $(( $(peak_kb time600.txt) / 1024 )) MiB"
rm -rf out60/*/framewise.floor.mp4 *.floor.mp4
