#!/usr/bin/env bash
# First run on a fresh Debian 12 machine: installs every package, builds the release
# preset, speaks the bundled example story with espeak-ng and runs render-compare on it with
# the bundled defaults (committed models, default head). Prints where the MP4s are.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset release
cmake --build --preset release

mkdir -p out
story_wav=out/example_story.wav
if [ ! -s "$story_wav" ]; then
  # espeak-ng's own voice at 150 words per minute: about 77 s of speech, one full minute.
  espeak-ng -s 150 -f examples/story.txt -w "$story_wav.part"
  mv "$story_wav.part" "$story_wav"
fi
./build/release/cli/render-compare "$story_wav" --out out/example "$@"
echo
echo "quickstart: the comparison videos are in $(pwd)/out/example/ (see manifest.json there)"
