#!/usr/bin/env bash
# The whole test suite from a clean clone: installs what is missing, builds the `ci` preset
# (optimised, warnings as errors) and runs every test (labels unit, golden, e2e, data).
# Data tests read ../shared/data, or HEADWARP_DATA_DIR, and skip with a message without it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset ci
cmake --build --preset ci
ctest --preset ci -j "$(nproc)"
