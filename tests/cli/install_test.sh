#!/usr/bin/env bash
# cmake --install BUILD --prefix WORK/prefix, then, from a folder outside the build and the
# source tree and without HEADWARP_HOME: the installed headwarp renders with the installed
# scene, synthesises with the installed model, and `stimuli plan` writes the installed
# executable and the installed model and scene (absolute, hashed) into the plan.
#   install_test.sh BUILD_DIR WORK_DIR
set -euo pipefail
build="$1"
work="$2"
rm -rf "$work"
mkdir -p "$work/run"
prefix="$work/prefix"
cmake --install "$build" --prefix "$prefix" >"$work/install.log"
unset HEADWARP_HOME
cd "$work/run"
fail() { echo "install_test: $*" >&2; exit 1; }

for f in bin/headwarp bin/render-compare share/headwarp/models/default.json \
         share/headwarp/models/framewise.json share/headwarp/scenes/default.json \
         share/headwarp/scenes/default_head.glb; do
  [ -e "$prefix/$f" ] || fail "missing $prefix/$f"
done
[ ! -e "$prefix/share/headwarp/scenes/generator" ] || fail "the scene generator was installed"

"$prefix/bin/headwarp" render --pose-deg 0,10,0 --width 32 --height 36 -o still.png
[ -s still.png ] || fail "no still rendered"

espeak-ng -s 160 -w speech.wav "an installed headwarp"
"$prefix/bin/headwarp" synth speech.wav -o curve.csv 2>synth.log
grep -qF "$prefix/share/headwarp/models/default.json" synth.log ||
  fail "synth did not use the installed model: $(cat synth.log)"

printf 'HIERARCHY' >s0.bvh
cat >study.json <<'JSON'
{"name": "inst", "design": "all_pairs", "participants": 1, "comparisons_per_participant": 2,
 "systems": [{"id": "template"}, {"id": "framewise"}],
 "stories": [{"id": "s0", "audio": "speech.wav", "segments_s": [0, 0.5]}]}
JSON
"$prefix/bin/headwarp" stimuli plan study.json -o plan --max-array-size 1001
grep -qF "then HEADWARP='$prefix/bin/headwarp'; fi" plan/render_array.sbatch ||
  fail "the Slurm script does not name the installed headwarp: $(grep HEADWARP= plan/render_array.sbatch)"
grep -qF "\"left_model\": \"$prefix/share/headwarp/models/" plan/plan.json ||
  fail "plan.json does not name the installed models"
grep -qF "\"scene\": \"$prefix/share/headwarp/scenes/default.json\"" plan/plan.json ||
  fail "plan.json does not name the installed scene"
echo "install_test: ok ($prefix)"
