#!/usr/bin/env bash
# Runs one libFuzzer target of tests/fuzz for a fixed time (docs/reliability.md):
#   scripts/fuzz.sh TARGET SECONDS [extra libFuzzer flags]   e.g. scripts/fuzz.sh bvh 600
#   scripts/fuzz.sh --list                                   the targets
# Builds the `fuzz` preset's target when needed (clang, -fsanitize=fuzzer,address,undefined).
# The corpus starts from the committed seeds (tests/fuzz/seeds/TARGET) plus, when present,
# matching files of ../shared/data (or $HEADWARP_DATA_DIR), read in place, never copied into
# the repository; new inputs go to build/fuzz/corpus/TARGET. A crash, leak, sanitizer report,
# time-out (-timeout, 10 s an input) or out-of-memory (-rss_limit_mb) stops the run with exit
# 1 and leaves the reproducer as build/fuzz/findings/TARGET/crash-* (or leak-, timeout-,
# oom-); replay one with `build/fuzz/tests/fuzz/fuzz_TARGET FILE`. The last line of the log
# (build/fuzz/logs/TARGET.log) has libFuzzer's totals: executions, cov (edges), ft (features).
set -euo pipefail
cd "$(dirname "$0")/.."
targets=(audio wav_header bvh npy rotation_csv marker_csv gltf scene_config template_model
         corpus study answers plan_key)
if [ "${1:-}" = "--list" ]; then printf '%s\n' "${targets[@]}"; exit 0; fi
if [ $# -lt 2 ]; then echo "usage: scripts/fuzz.sh TARGET SECONDS [libFuzzer flags]" >&2; exit 1; fi
target=$1 seconds=$2
shift 2
case " ${targets[*]} " in *" $target "*) ;; *) echo "fuzz.sh: unknown target '$target' (--list)" >&2; exit 1;; esac

build=build/fuzz
if [ ! -f "$build/build.ninja" ]; then cmake --preset fuzz >/dev/null; fi
cmake --build "$build" --target "fuzz_$target" >/dev/null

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
