#!/usr/bin/env bash
# semap's SLAM beside DSO (../shared/anchors/dso, preset=2, three runs each) on the synthetic
# handheld room, one run after the other on this machine: frames with a pose, ATE (Sim3), ATE
# as a share of the path, frames/s and peak memory. Prints a markdown table.
# Usage: scripts/bench/slam_vs_dso.sh [SEEDS="1 2 3 4 5 6 7 8"] [WIDTHxHEIGHT=640x480]
#        [FRAMES=300] [WORKDIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
semap=${SEMAP:-$root/build/semap}
anchor=${SEMAP_SHARED_DIR:-$root/../shared}/anchors/dso
seeds=${1:-"1 2 3 4 5 6 7 8"}
size=${2:-640x480}
frames=${3:-300}
work=${4:-${TMPDIR:-/tmp}/semap-slam-vs-dso}
[[ -x $anchor/run.sh ]] || { echo "no DSO anchor at $anchor" >&2; exit 1; }
mkdir -p "$work"

ate() {  # ate GT EST: "rmse_m percent_of_path" (or "- -" when too few poses)
  "$semap" eval traj --gt "$1" --est "$2" --json - 2>/dev/null | /usr/bin/python3 -c '
import json, sys
try:
    e = json.load(sys.stdin); print(e["ate_rmse_m"], 100 * e["ate_rmse_m"] / e["ground_truth_length_m"])
except Exception:
    print("- -")' || echo "- -"
}

echo "| seed | system | frames with a pose | ATE (Sim3) | ATE / path | frames/s | tracking frames/s | peak memory |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for seed in $seeds; do
  seq=$work/handheld_${size}_s$seed
  [[ -f $seq/groundtruth.txt ]] || "$semap" synth --scene indoor --trajectory handheld \
    --frames "$frames" --seed "$seed" --width "${size%x*}" --height "${size#*x}" --no-video \
    -o "$seq" -q >/dev/null
  "$semap" bench slam "$seq" > "$work/semap_s$seed.json" 2>/dev/null
  /usr/bin/python3 - "$work/semap_s$seed.json" "$seed" "$frames" <<'PY'
import json, sys
j, seed, frames = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
e = j["trajectory_error"]
print(f"| {seed} | semap | {j['tracked']}/{frames} | {100 * e['ate_rmse_m']:.2f} cm |"
      f" {e['ate_percent_of_path']:.2f} % | {j['whole_slam_fps']:.1f} |"
      f" {j['tracking_only_fps']:.1f} | {j['peak_memory_mb']:.0f} MB |")
PY
  rows=()
  for run in 1 2 3; do
    out=$work/dso_s${seed}_r$run
    rm -rf "$out"
    peak=$( { /usr/bin/time -f "%M" "$anchor/run.sh" "$seq" "$out" -- preset=2 >/dev/null 2>"$out.log"; } 2>&1; tail -1 "$out.log")
    placed=$(wc -l < "$out/trajectory.txt")
    seconds=$(cat "$out/seconds.txt")
    read -r rmse percent <<< "$(ate "$seq/groundtruth.txt" "$out/trajectory.txt")"
    rows+=("$placed $rmse $percent $seconds ${peak//[^0-9]/}")
  done
  /usr/bin/python3 - "$seed" "$frames" "${rows[@]}" <<'PY'
import statistics, sys
seed, frames, rows = sys.argv[1], int(sys.argv[2]), [r.split() for r in sys.argv[3:]]
def med(i, f=float):
    v = [f(r[i]) for r in rows if r[i] != "-"]
    return statistics.median(v) if v else float("nan")
def span(i, scale=1):  # "low-high" over the runs, or one value when they agree
    v = [scale * float(r[i]) for r in rows if r[i] != "-"]
    return "-".join(sorted({f"{min(v):.2f}", f"{max(v):.2f}"}, key=float)) if v else "-"
print(f"| {seed} | DSO preset=2, median of {len(rows)} (range) | {med(0, int):.0f}/{frames} |"
      f" {100 * med(1):.2f} cm ({span(1, 100)}) | {med(2):.2f} % ({span(2)}) |"
      f" {frames / med(3):.1f} | | {med(4) / 1024:.0f} MB |")
PY
done
