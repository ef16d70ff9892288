#!/usr/bin/env bash
# A study rendered on a real Slurm (label `slurm`): scripts/slurm-local.sh start runs a
# one-node cluster (.ci/run does it before the tests). Skips (exit 77) where none answers.
#   slurm_e2e_test.sh HEADWARP WORK_DIR
# The study: one story of espeak-ng speech cut into three 3 s segments, two participants,
# design all_pairs over three systems (the template model and two `files` systems, one from a
# BVH and one from a CSV), the real renderer at 128x144, one CPU per array task. Then:
#   1. the `sbatch` line `stimuli plan` prints, run unchanged: every video h264 + aac, 3 s,
#      its audio the story's slice (cross-correlation with the story's samples);
#   2. resubmitted: nothing rendered, no video touched;
#   3. one video deleted and one truncated: those two rendered again, only those;
#   4. scancel in the middle of the array, then resubmitted: complete;
#   5. two submissions at once: no corrupt file, every .done valid;
#   6. slurmctld restarted with MaxArraySize 4: the old plan's 6-task array is refused, a new
#      plan's printed line submits all of its videos (MaxArraySize restored afterwards).
# Timings (per video and whole array, from the Slurm logs) are printed at the end.
set -euo pipefail
headwarp="$1"
work="$2"
export SLURM_CONF="${SLURM_CONF:-${HEADWARP_SLURM_DIR:-/tmp/headwarp-slurm}/slurm.conf}"
if ! command -v sbatch >/dev/null || [ ! -f "$SLURM_CONF" ] ||
  ! sinfo -h -o %T 2>/dev/null | grep -E >/dev/null '^(idle|mixed|allocated)'; then
  echo "slurm_e2e_test: SKIPPED: no local Slurm cluster answers (SLURM_CONF=$SLURM_CONF);" \
    "start one with scripts/slurm-local.sh start"
  exit 77
fi
rm -rf "$work"
mkdir -p "$work"
cd "$work"
t_start=$(date +%s)
# Debian's python3 (with python3-numpy, scripts/install-deps.sh) even when another is on PATH.
py=/usr/bin/python3
[ -x "$py" ] || py=python3
fail() {
  echo "slurm_e2e_test: FAILED: $*" >&2
  exit 1
}
# slurmctld reads MaxArraySize when it starts (`scontrol reconfigure` shows the new value but
# submissions keep the old limit), so the test restarts it with its own value, by pid file.
restart_slurmctld() {  # restart_slurmctld MAX_ARRAY_SIZE
  local pidfile pid i
  pidfile=$(scontrol show config | sed -n 's/^SlurmctldPidFile *= *//p')
  sed -i "s/^MaxArraySize=.*/MaxArraySize=$1/" "$SLURM_CONF"
  pid=$(cat "$pidfile")
  kill "$pid"
  for i in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
  slurmctld -f "$SLURM_CONF"
  for i in $(seq 1 60); do
    sinfo -h -o %T 2>/dev/null | grep -E >/dev/null '^(idle|mixed|allocated)' && return 0
    sleep 1
  done
  fail "slurmctld did not come back with MaxArraySize=$1"
}
original_max_array_size=$(sed -n 's/^MaxArraySize=//p' "$SLURM_CONF")
restore_max_array_size() {
  if [ "$(sed -n 's/^MaxArraySize=//p' "$SLURM_CONF")" != "$original_max_array_size" ]; then
    restart_slurmctld "$original_max_array_size" || true
  fi
}
trap restore_max_array_size EXIT

# ---- inputs: a story and two other generators' motion files ----
espeak-ng -s 150 -w story.wav "The quick brown fox jumps over the lazy dog. \
  She sells sea shells by the sea shore, and the shells she sells are surely sea shells. \
  Peter Piper picked a peck of pickled peppers."
"$headwarp" synth story.wav --system framewise -o mine_bvh.bvh 2>/dev/null
"$headwarp" synth story.wav --seed 9 --amplitude-scale 1.5 -o mine_csv.csv 2>/dev/null
cat >study.json <<'JSON'
{"name": "slurm_e2e", "seed": 3, "design": "all_pairs", "participants": 2,
 "comparisons_per_participant": 3, "segment_duration_s": 3, "width_px": 128, "height_px": 144,
 "systems": [{"id": "template"}, {"id": "bvhsys", "source": "files"},
             {"id": "csvsys", "source": "files"}],
 "stories": [{"id": "s01", "audio": "story.wav", "segments_s": [0, 3, 6],
              "motion": {"bvhsys": "mine_bvh.bvh", "csvsys": "mine_csv.csv"}}]}
JSON

plan_study() {  # plan_study DIR: plans with one CPU per task, prints the sbatch line
  "$headwarp" stimuli plan study.json -o "$1" --cpus-per-task 1 2>&1 | tee "$1.log" >&2
  sed -n 's/.*(or on Slurm: \(sbatch [^)]*\)).*/\1/p' "$1.log"
}
submit() {  # submit LINE: runs the printed line unchanged, prints the job id
  local out
  out=$(eval "$1")
  echo "$out" >&2
  sed -n 's/^Submitted batch job \([0-9]*\)$/\1/p' <<<"$out"
}
wait_for() {  # wait_for JOBID...: until none of them is queued or running
  local i
  for i in $(seq 1 600); do
    if [ -z "$(squeue -h -j "$(
      IFS=,
      echo "$*"
    )" 2>/dev/null)" ]; then return 0; fi
    sleep 1
  done
  fail "jobs $* still in the queue after 10 minutes"
}
check_videos() {  # check_videos PLAN: every job's video is complete, h264 + aac, the story's audio
  "$py" - "$1" <<'PY'
import json, subprocess, sys
import numpy as np
plan_dir = sys.argv[1]
plan = json.load(open(plan_dir + "/plan.json"))
def pcm(args):
    raw = subprocess.run(["ffmpeg", "-v", "error"] + args + ["-f", "f32le", "-ac", "1",
                          "-ar", "16000", "-"], check=True, capture_output=True).stdout
    return np.frombuffer(raw, dtype=np.float32)
bad = []
for job in plan["jobs"]:
    path = f"{plan_dir}/{job['output']}"
    probe = json.loads(subprocess.run(
        ["ffprobe", "-v", "error", "-show_streams", "-show_format", "-of", "json", path],
        capture_output=True, text=True).stdout or "{}")
    codecs = sorted(s["codec_name"] for s in probe.get("streams", []))
    dur = float(probe.get("format", {}).get("duration", 0))
    if codecs != ["aac", "h264"] or abs(dur - job["duration_s"]) > 0.25:
        bad.append(f"{path}: streams {codecs}, {dur} s"); continue
    got = pcm(["-i", path])
    want = pcm(["-ss", str(job["start_s"]), "-t", str(job["duration_s"]), "-i", job["audio"]])
    n = min(len(got), len(want)) - 800
    best = max(np.dot(got[400 + d:400 + d + n - 800], want[400:400 + n - 800]) /
               (np.linalg.norm(got[400 + d:400 + d + n - 800]) *
                np.linalg.norm(want[400:400 + n - 800]) + 1e-12) for d in range(-320, 321, 4))
    if best < 0.9:
        bad.append(f"{path}: audio correlation with the story's slice {best:.3f}")
    done = open(path + ".done").read().strip()
    if len(done) != 64:
        bad.append(f"{path}.done: {done!r}")
if bad:
    print("\n".join(bad)); sys.exit(1)
print(f"check_videos: {len(plan['jobs'])} videos ok")
PY
}
mtimes() { stat -c '%n %Y.%y' "$1"/videos/*.mp4; }
rendered_in_logs() {  # rendered_in_logs PLAN JOBID: videos the job's tasks rendered
  cat "$1"/slurm/"$2"_*.out | sed -n 's/.*stimuli: \([0-9]*\) rendered.*/\1/p' |
    awk '{s += $1} END {print s + 0}'
}

# ---- 1. the printed line, unchanged ----
line=$(plan_study plan)
[ -n "$line" ] || fail "stimuli plan printed no sbatch line"
echo "printed: $line"
njobs=$("$py" -c 'import json; print(len(json.load(open("plan/plan.json"))["jobs"]))')
t0=$(date +%s.%N)
id1=$(submit "$line")
wait_for "$id1"
t1=$(date +%s.%N)
check_videos plan || fail "videos of the first submission"
[ "$(rendered_in_logs plan "$id1")" -eq "$njobs" ] || fail "first submission rendered $(rendered_in_logs plan "$id1") of $njobs"

# ---- 2. resubmitted: nothing rendered ----
before=$(mtimes plan)
id2=$(submit "$line")
wait_for "$id2"
[ "$(rendered_in_logs plan "$id2")" -eq 0 ] || fail "the resubmission rendered videos"
[ "$(mtimes plan)" = "$before" ] || fail "the resubmission touched videos"

# ---- 3. one deleted, one truncated: only those ----
mapfile -t videos < <(ls plan/videos/*.mp4)
rm "${videos[0]}"
truncate -s 2000 "${videos[1]}"
id3=$(submit "$line")
wait_for "$id3"
[ "$(rendered_in_logs plan "$id3")" -eq 2 ] || fail "repair rendered $(rendered_in_logs plan "$id3"), not 2"
for v in "${videos[@]:2}"; do
  grep -qF "$v $(stat -c '%Y.%y' "$v")" <<<"$before" || fail "$v was rendered again"
done
check_videos plan || fail "videos after the repair"

# ---- 4. scancel mid-array, then resubmit ----
rm plan/videos/*.mp4
id4=$(submit "$line")
for i in $(seq 1 300); do
  [ "$(ls plan/videos/*.mp4 2>/dev/null | wc -l)" -ge 1 ] && break
  sleep 0.2
done
scancel "$id4"
wait_for "$id4"
left=$(ls plan/videos/*.mp4 2>/dev/null | wc -l)
echo "after scancel: $left of $njobs videos"
[ "$left" -lt "$njobs" ] || fail "scancel came too late to interrupt anything"
id5=$(submit "$line")
wait_for "$id5"
check_videos plan || fail "videos after scancel and resubmission"

# ---- 5. two submissions at once ----
rm plan/videos/*.mp4
id6=$(submit "$line")
id7=$(submit "$line")
wait_for "$id6" "$id7"
check_videos plan || fail "videos after two overlapping submissions"
busy=$(cat plan/slurm/"$id6"_*.out plan/slurm/"$id7"_*.out | grep -c "being rendered by another worker (" || true)
echo "overlapping submissions: $(rendered_in_logs plan "$id6") + $(rendered_in_logs plan "$id7") rendered, $busy left to the other worker"
[ $(($(rendered_in_logs plan "$id6") + $(rendered_in_logs plan "$id7"))) -eq "$njobs" ] ||
  fail "overlapping submissions rendered some video twice or not at all"
ls -a plan/videos | grep -E '\.lock$|^\.v' && fail "lock or temporary files left behind"

# ---- 6. a plan larger than a lowered MaxArraySize ----
restart_slurmctld 4
scontrol show config | grep -E >/dev/null '^MaxArraySize += 4$' || fail "MaxArraySize did not become 4"
# The old plan's array (9 tasks) is now refused, as on any cluster with a smaller limit.
if eval "$line" 2>/dev/null; then fail "a 6-task array was accepted under MaxArraySize 4"; fi
line_big=$(plan_study plan_small_array)
grep -q '^#SBATCH --array=0-3$' plan_small_array/render_array.sbatch ||
  fail "the plan's array does not fit MaxArraySize 4: $(grep array plan_small_array/render_array.sbatch)"
id8=$(submit "$line_big")
wait_for "$id8"
check_videos plan_small_array || fail "videos of the plan under MaxArraySize 4"
restore_max_array_size

# ---- timings ----
"$py" - "$t0" "$t1" "$njobs" plan "$id1" <<'PY'
import glob, re, sys
t0, t1, n, plan, job = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
per = []
for log in glob.glob(f"{plan}/slurm/{job}_*.out"):
    for m in re.finditer(r"stimuli: 1 rendered.* threads, ([0-9.]+) s", open(log).read()):
        per.append(float(m.group(1)))
per.sort()
print(f"timing: first submission, {n} videos: {t1 - t0:.1f} s wall from sbatch to an empty queue")
if per:
    print(f"timing: per video (one task, one CPU, inside headwarp): min {per[0]:.1f} s, "
          f"median {per[len(per) // 2]:.1f} s, max {per[-1]:.1f} s over {len(per)} videos")
PY
echo "slurm_e2e_test: ok in $(($(date +%s) - t_start)) s"
