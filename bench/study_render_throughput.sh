#!/usr/bin/env bash
# Whole-process throughput of `headwarp stimuli render`: plans a study whose videos are
# one-minute segments, renders them with --jobs 1 and --jobs 2 under /usr/bin/time -v, and
# prints videos/hour for each and their ratio (the reference is --jobs 1 in the same run).
#   bench/study_render_throughput.sh BUILD/cli/headwarp [VIDEOS] [--preview]
# Without --preview it uses the real renderer (RenderStimulus), once wired into the CLI.
set -euo pipefail
cli="$1"; videos="${2:-20}"; mode="${3:-}"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
# design all_pairs with 2 systems and `layout: separate`: every segment needs 2 videos.
segments=$(( (videos + 1) / 2 ))
ffmpeg -nostdin -loglevel error -y -f lavfi -i "sine=frequency=200:sample_rate=16000:duration=$((60 * segments))" "$work/story.wav"
cat > "$work/study.json" <<JSON
{"name": "throughput", "design": "all_pairs", "participants": $segments,
 "comparisons_per_participant": 1, "segment_duration_s": 60, "strict_balance": false,
 "systems": [{"id": "template"}, {"id": "framewise"}],
 "stories": [{"id": "story", "audio": "story.wav", "duration_s": $((60 * segments))}]}
JSON
"$cli" -q stimuli plan "$work/study.json" -o "$work/plan"
n=$(grep -c '"output"' "$work/plan/plan.json")
for jobs in 1 2; do
  rm -rf "$work/plan/videos"; mkdir -p "$work/plan/videos"
  /usr/bin/time -v "$cli" stimuli render "$work/plan" --jobs "$jobs" $mode 2> "$work/time_$jobs.txt"
  wall=$(grep "Elapsed (wall clock)" "$work/time_$jobs.txt" | awk '{print $NF}')
  secs=$(python3 -c "p='$wall'.split(':'); print(sum(float(x)*60**i for i,x in enumerate(reversed(p))))")
  cpu=$(grep "Percent of CPU" "$work/time_$jobs.txt" | awk '{print $NF}')
  rate=$(python3 -c "print(round($n * 3600 / $secs))")
  echo "jobs=$jobs videos=$n wall_s=$secs cpu=$cpu videos_per_hour=$rate"
  eval "rate_$jobs=$rate"
done
python3 -c "print('speed-up --jobs 2 vs --jobs 1: %.2f' % ($rate_2 / $rate_1))"
