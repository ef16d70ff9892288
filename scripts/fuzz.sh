#!/usr/bin/env bash
# Runs one libFuzzer target of tests/fuzz for a fixed time (docs/reliability.md):
#   scripts/fuzz.sh TARGET SECONDS [extra libFuzzer flags]   e.g. scripts/fuzz.sh bvh 600
#   scripts/fuzz.sh --list                                   the targets
#   scripts/fuzz.sh --all SECONDS [JOBS]   every target, JOBS (default 2) at a time (CI)
# Builds the `fuzz` preset's target when needed (clang, -fsanitize=fuzzer,address,undefined).
# The corpus starts from the committed seeds (tests/fuzz/seeds/TARGET) plus, when present,
# matching files of ../shared/data (or $HEADWARP_DATA_DIR), read in place, never copied into
# the repository; new inputs go to build/fuzz/corpus/TARGET. A crash, leak, sanitizer report,
# time-out (-timeout, 10 s an input) or out-of-memory (-rss_limit_mb) stops the run with exit
# 1 and leaves the reproducer as build/fuzz/findings/TARGET/crash-* (or leak-, timeout-,
# oom-); replay one with `build/fuzz/tests/fuzz/fuzz_TARGET FILE`. The last line of the log
# (build/fuzz/logs/TARGET.log) has libFuzzer's totals: executions, cov (edges), ft (features).
# --all builds every target once, clears build/fuzz/findings, runs the targets JOBS at a time
# and, for each target with a finding, prints its reproducer's path and the log's report (the
# stack); it exits 1 when any target had one. Builds use HEADWARP_BUILD_JOBS jobs (default 1).
set -euo pipefail
cd "$(dirname "$0")/.."
targets=(audio wav_header bvh npy rotation_csv marker_csv gltf scene_config template_model
         corpus study answers plan_key)
build=build/fuzz
jobs=${HEADWARP_BUILD_JOBS:-1}
if [ "${1:-}" = "--list" ]; then printf '%s\n' "${targets[@]}"; exit 0; fi
if [ "${1:-}" = "--all" ]; then
  if [ $# -lt 2 ]; then echo "usage: scripts/fuzz.sh --all SECONDS [JOBS]" >&2; exit 1; fi
  seconds=$2 parallel=${3:-2}
  if [ ! -f "$build/build.ninja" ]; then cmake --preset fuzz >/dev/null; fi
  cmake --build "$build" -j "$jobs" --target headwarp_fuzz_targets >/dev/null
  rm -rf "$build/findings"
  # Each run's own output goes to build/fuzz/logs/TARGET.out; a finding's report follows.
  mkdir -p "$build/logs"
  printf '%s\n' "${targets[@]}" |
    HEADWARP_FUZZ_BUILT=1 xargs -P "$parallel" -I{} sh -c \
      'bash scripts/fuzz.sh {} "$0" > build/fuzz/logs/{}.out 2>&1 || echo {} >> build/fuzz/logs/failed' \
      "$seconds"
  failed=()
  [ -f "$build/logs/failed" ] && mapfile -t failed < "$build/logs/failed" && rm "$build/logs/failed"
  for t in "${targets[@]}"; do
    totals=$(grep -aE '^#[0-9]+.*(DONE|cov:)' "$build/logs/$t.log" 2>/dev/null | tail -1 || true)
    echo "fuzz.sh: $t: ${totals:-no totals}"
  done
  if [ ${#failed[@]} -eq 0 ]; then echo "fuzz.sh: all ${#targets[@]} targets ran $seconds s, no finding"; exit 0; fi
  for t in "${failed[@]}"; do
    echo "fuzz.sh: FINDING in $t; reproducer(s):" >&2
    ls -1d "$build/findings/$t"/* >&2 2>/dev/null || echo "  (none written; see $build/logs/$t.log)" >&2
    echo "replay: $build/tests/fuzz/fuzz_$t FILE; the report:" >&2
    grep -aE -A60 '^==[0-9]+==|runtime error|deadly signal|internal error on fuzz input|ERROR: libFuzzer' \
      "$build/logs/$t.log" | head -80 >&2 || tail -40 "$build/logs/$t.log" >&2
  done
  exit 1
fi
if [ $# -lt 2 ]; then echo "usage: scripts/fuzz.sh TARGET SECONDS [libFuzzer flags]" >&2; exit 1; fi
target=$1 seconds=$2
shift 2
case " ${targets[*]} " in *" $target "*) ;; *) echo "fuzz.sh: unknown target '$target' (--list)" >&2; exit 1;; esac

if [ -z "${HEADWARP_FUZZ_BUILT:-}" ]; then
  if [ ! -f "$build/build.ninja" ]; then cmake --preset fuzz >/dev/null; fi
  cmake --build "$build" -j "$jobs" --target "fuzz_$target" >/dev/null
fi

data=${HEADWARP_DATA_DIR:-../shared/data}
corpus=$build/corpus/$target findings=$build/findings/$target logs=$build/logs
mkdir -p "$corpus" "$findings" "$logs"
dirs=("$corpus")
[ -d "tests/fuzz/seeds/$target" ] && dirs+=("tests/fuzz/seeds/$target")
# Third-party files as extra seeds, linked from a scratch folder (never committed).
case $target in
  audio) pattern='*.wav' ;; wav_header) pattern='' ;; bvh) pattern='*.bvh' ;;
  npy) pattern='*.np[yz]' ;; rotation_csv|marker_csv|answers) pattern='*.csv' ;;
  gltf) pattern='*.gl[tb]*' ;; *) pattern='*.json' ;;
esac
if [ -n "$pattern" ] && [ -d "$data" ]; then
  shared=$build/shared-seeds/$target
  rm -rf "$shared" && mkdir -p "$shared"
  i=0
  while IFS= read -r f; do
    # Targets whose first input byte picks a mode get the file behind the right mode byte.
    case $target:$f in
      audio:*|rotation_csv:*|gltf:*.glb) { printf '\001'; cat "$f"; } > "$shared/$i" ;;
      gltf:*) { printf '\000'; cat "$f"; } > "$shared/$i" ;;
      *) ln -sf "$(realpath "$f")" "$shared/$i" ;;
    esac
    i=$((i + 1))
  done < <(find -L "$data" -type f -name "$pattern" -size -1024k 2>/dev/null | sort | head -200)
  dirs+=("$shared")
fi
# The repository's own scenes, models and corpus as seeds too (behind a mode byte where the
# target takes one).
repo=$build/repo-seeds/$target
rm -rf "$repo" && mkdir -p "$repo"
case $target in
  scene_config) cp scenes/*.json "$repo/" ;;
  gltf) { printf '\001'; cat scenes/default_head.glb; } > "$repo/default_head" ;;
  template_model)
    { printf '\000'; cat models/default.json; } > "$repo/default"
    { printf '\001'; cat models/framewise.json; } > "$repo/framewise"
    { printf '\001'; cat models/le2012.json; } > "$repo/le2012" ;;
  corpus) cp models/corpus_shared.json "$repo/" ;;
esac
dirs+=("$repo")
case $target in
  scene_config|template_model|corpus|study|plan_key) dict=json ;; *) dict=$target ;;
esac
dict_flag=()
[ -f "tests/fuzz/dicts/$dict.dict" ] && dict_flag=(-dict="tests/fuzz/dicts/$dict.dict")
echo "fuzz.sh: $target for $seconds s (corpus: ${dirs[*]})"
set +e
"$build/tests/fuzz/fuzz_$target" "${dirs[@]}" "${dict_flag[@]}" -max_total_time="$seconds" \
  -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 -max_len=262144 -print_final_stats=1 \
  -artifact_prefix="$findings/" "$@" 2>&1 | tee "$logs/$target.log" | grep -E '^#|ERROR|SUMMARY|^Done' | tail -5
rc=${PIPESTATUS[0]}
set -e
if [ "$rc" -ne 0 ]; then
  echo "fuzz.sh: $target FAILED (exit $rc); reproducer(s) in $findings/:" >&2
  ls -1 "$findings" >&2
fi
exit "$rc"
