#!/usr/bin/env bash
# ctest entry: render-compare on a few seconds of espeak-ng speech, then every MP4 must load
# and play to its end in Debian's headless Chromium, as participants will watch it.
# playwright-core comes from the study page test's lock file (tests/study/browser).
#   run_playback_test.sh PATH/TO/render-compare WORK_DIR
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
pw="$here/../../study/browser"
if [ ! -d "$pw/node_modules/playwright-core" ]; then
  (cd "$pw" && npm ci --no-audit --no-fund --loglevel=error)
fi
rm -rf "$2"
mkdir -p "$2"
espeak-ng -s 160 -w "$2/story.wav" "The keeper climbed the steps, lit the lamp and watched the sea."
"$1" "$2/story.wav" --out "$2/out" --size 320x360
exec node "$here/playback_test.mjs" --dir "$2/out/segment_000" --playwright "$pw"
