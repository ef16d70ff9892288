#!/usr/bin/env bash
# Whole-process timings of headwarp::media against the ffmpeg command line, in the same run
# (figures in docs/media.md):
#   1. DecodeAudio of one hour of 44.1 kHz stereo 16-bit WAV to 16 kHz mono: wall seconds,
#      times real time, peak RSS (/usr/bin/time -v) against the decoded output size; and
#      `ffmpeg -i hour.wav -ac 1 -ar 16000 -f f32le` with the SoX resampler as a reference.
#   2. Mp4Writer (default options: libx264 veryfast CRF 20, yuv420p, BT.709) on 1500 raw
#      1280x720 rgb24 frames read one at a time from a file, against the ffmpeg CLI encoding the
#      same raw file with the same settings. Runs alternate (REPS each); the ratio uses medians.
#
# usage: bench/media_timing.sh [BUILD_DIR (default build/release)] [REPS (default 3)]
# Needs ~5 GB in ${TMPDIR:-/tmp}/headwarp-media-timing (kept between runs; delete it after).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build/release}
REPS=${2:-3}
BENCH="$BUILD/bench/media_bench"
WORK="${TMPDIR:-/tmp}/headwarp-media-timing"
mkdir -p "$WORK"
[ -x "$BENCH" ] || { echo "build media_bench first: cmake --build $BUILD --target media_bench" >&2; exit 1; }

# timed LABEL CMD... -> appends "LABEL wall_s cpu_s maxrss_kb" to $WORK/times.txt
timed() {
  local label=$1; shift
  /usr/bin/time -v -o "$WORK/time.log" "$@" > "$WORK/out.log" 2>&1 || { cat "$WORK/out.log" >&2; exit 1; }
  local wall user sys rss
  wall=$(grep 'Elapsed (wall clock)' "$WORK/time.log" | awk '{print $NF}' |
         awk -F: '{ if (NF == 3) print $1*3600 + $2*60 + $3; else print $1*60 + $2 }')
  user=$(grep 'User time' "$WORK/time.log" | awk '{print $NF}')
  sys=$(grep 'System time' "$WORK/time.log" | awk '{print $NF}')
  rss=$(grep 'Maximum resident' "$WORK/time.log" | awk '{print $NF}')
  echo "$label $wall $(awk -v u="$user" -v s="$sys" 'BEGIN {print u + s}') $rss" | tee -a "$WORK/times.txt"
}

median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

: > "$WORK/times.txt"
echo "# machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"

# ---- 1. decode one hour ----
if [ ! -f "$WORK/hour.wav" ]; then
  ffmpeg -nostdin -v error -y -f lavfi -i "sine=f=440:r=44100:d=3600" \
    -f lavfi -i "anoisesrc=r=44100:a=0.2:d=3600:c=pink" \
    -filter_complex "[0][1]amerge=inputs=2" -c:a pcm_s16le "$WORK/hour.wav"
fi
cat "$WORK/hour.wav" > /dev/null  # page cache, so both readers see the same disk state
timed decode "$BENCH" --decode "$WORK/hour.wav" 16000
cat "$WORK/out.log"
timed ffmpeg_decode ffmpeg -nostdin -v error -y -i "$WORK/hour.wav" \
  -af aresample=resampler=soxr -ac 1 -ar 16000 -f f32le "$WORK/hour_16k.f32"
out_mb=230.4  # 3600 s * 16000 Hz * 4 bytes
awk -v out="$out_mb" '$1 == "decode" {
  printf "DecodeAudio 1 h 44.1 kHz stereo -> 16 kHz mono: %.2f s wall (%.0fx real time), %.2f s CPU, peak RSS %.1f MB = %.2fx the %.1f MB output\n",
         $2, 3600 / $2, $3, $4 / 1000, ($4 / 1000) / out, out }
  $1 == "ffmpeg_decode" { printf "ffmpeg CLI, same conversion:                      %.2f s wall (%.0fx real time), %.2f s CPU\n", $2, 3600 / $2, $3 }' \
  "$WORK/times.txt"

# ---- 2. encode 1500 frames of 1280x720 ----
FRAMES="$WORK/frames_1280x720x1500.rgb"
[ -f "$FRAMES" ] || "$BENCH" --make-frames "$FRAMES" 1500 1280 720
cat "$FRAMES" > /dev/null
for rep in $(seq "$REPS"); do
  timed ffmpeg_encode ffmpeg -nostdin -v error -y -f rawvideo -pix_fmt rgb24 -s 1280x720 -r 25 \
    -i "$FRAMES" -vf scale=out_color_matrix=bt709:out_range=tv -c:v libx264 -preset veryfast \
    -crf 20 -pix_fmt yuv420p -colorspace bt709 -color_primaries bt709 -color_trc bt709 \
    -movflags +faststart "$WORK/ffmpeg.mp4"
  timed mp4writer "$BENCH" --encode "$FRAMES" 1500 1280 720 "$WORK/mp4writer.mp4"
done
for label in ffmpeg_encode mp4writer; do
  w=$(awk -v l=$label '$1 == l {print $2}' "$WORK/times.txt" | median)
  c=$(awk -v l=$label '$1 == l {print $3}' "$WORK/times.txt" | median)
  echo "$label median: wall $w s ($(awk -v w="$w" 'BEGIN {printf "%.1f", 1500 / w}') fps), CPU $c s"
  eval "${label}_wall=$w; ${label}_cpu=$c"
done
awk -v a="$mp4writer_wall" -v b="$ffmpeg_encode_wall" -v c="$mp4writer_cpu" -v d="$ffmpeg_encode_cpu" \
  'BEGIN {printf "Mp4Writer / ffmpeg CLI: wall %.3f, CPU %.3f\n", a / b, c / d}'
echo "output sizes: ffmpeg $(stat -c %s "$WORK/ffmpeg.mp4") bytes, Mp4Writer $(stat -c %s "$WORK/mp4writer.mp4") bytes"
