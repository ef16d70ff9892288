#!/usr/bin/env bash
# ctest entry for the page test: installs playwright-core from the lock file when
# node_modules is missing (it drives Debian's chromium; no browser is downloaded), then runs it.
#   run_page_test.sh PATH/TO/headwarp WORK_DIR
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
if [ ! -d node_modules/playwright-core ]; then
  npm ci --no-audit --no-fund --loglevel=error
fi
rm -rf "$2"
exec node page_test.mjs --cli "$1" --work "$2"
