#!/usr/bin/env bash
# Installs every Debian 12 package headwarp needs to build, test, benchmark and run its
# browser tests. Idempotent: installs only what is missing, and runs apt-get update only
# when something is. Needs root (or sudo).
#   scripts/install-deps.sh          # what building and the test suite need
#   scripts/install-deps.sh --ci     # also Blender, so the BVH import check runs (.ci/run)
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git clang-format time ccache
  # the fuzz preset: clang 14 with libFuzzer and the sanitizer runtimes
  clang libclang-rt-14-dev
  # libraries named by the project
  libeigen3-dev libtinygltf-dev libembree-dev libopenimageio-dev
  libavcodec-dev libavformat-dev libavutil-dev libswresample-dev libswscale-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libzip-dev libtbb-dev zlib1g-dev libssl-dev
  # command-line tools used by tests, benchmarks and the quickstart
  ffmpeg espeak-ng sox
  # figures
  python3 python3-numpy python3-matplotlib
  # browser tests (headless Chromium)
  chromium chromium-driver
)
# Blender (about 90 MB) only checks that Blender imports our BVH (tests/motion): CI installs
# it so the check runs there; elsewhere the test skips with a message when it is absent.
if [ "${1:-}" = "--ci" ]; then packages+=(blender); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# Node.js with npm drives the browser tests; the machine image may ship its own build
# (which conflicts with Debian's npm package), so install Debian's only when none is there.
if ! command -v npm >/dev/null 2>&1; then
  packages+=(nodejs npm)
  missing+=(nodejs npm)
fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
echo "install-deps: installing ${#missing[@]} missing packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
