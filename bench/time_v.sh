# Shared by the whole-process bench scripts (source it): figures from a `/usr/bin/time -v`
# report file. CPU time is user + system; wall time converts "h:mm:ss" or "m:ss.ss".
cpu_s() { awk -F': ' '/User time/ {u = $2} /System time/ {s = $2} END {print u + s}' "$1"; }
wall_s() { awk -F': ' '/Elapsed \(wall clock\)/ {n = split($2, p, ":"); s = 0;
  for (i = 1; i <= n; i++) s = s * 60 + p[i]; print s}' "$1"; }
peak_kb() { awk -F: '/Maximum resident set size/ {gsub(/ /, "", $2); print $2}' "$1"; }
# The median of the arguments (numbers).
median() { printf '%s\n' "$@" | sort -n |
  awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
