#!/usr/bin/env bash
# Frames lost by semap's SLAM on every `semap synth` trajectory (issue 25's robustness item):
# per trajectory, size and seed, the frames with a pose, the frames lost, relocalisations,
# map resets and the ATE as a share of the path. Prints a markdown table, then the totals.
# Usage: scripts/bench/slam_robustness.sh [SIZES="320x240 640x480"] [SEEDS="1 2 3"]
#        [TRAJECTORIES="handheld loop outward_loop rotation_start fast driving"]
#        [FRAMES=200] [WORKDIR]
# SEMAP_OPTIONS=FILE maps with `semap map --options FILE` instead of the defaults.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
semap=${SEMAP:-$root/build/semap}
sizes=${1:-"320x240 640x480"}
seeds=${2:-"1 2 3"}
trajectories=${3:-"handheld loop outward_loop rotation_start fast driving"}
frames=${4:-200}
work=${5:-${TMPDIR:-/tmp}/semap-slam-robustness}
mkdir -p "$work"
options=()
[[ -n ${SEMAP_OPTIONS:-} ]] && options=(--options "$SEMAP_OPTIONS")

echo "| trajectory | size | seed | with a pose | lost | relocalised | resets | ATE / path |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for trajectory in $trajectories; do
  scene=indoor
  [[ $trajectory == driving ]] && scene=outdoor
  for size in $sizes; do
    for seed in $seeds; do
      seq=$work/${trajectory}_${size}_s${seed}_f$frames
      [[ -f $seq/groundtruth.txt ]] || "$semap" synth --scene "$scene" --trajectory "$trajectory" \
        --frames "$frames" --seed "$seed" --width "${size%x*}" --height "${size#*x}" --no-video \
        -o "$seq" -q > /dev/null
      out=$seq.map
      rm -rf "$out"
      "$semap" map "$seq" -o "$out" --crf off "${options[@]}" -q > /dev/null 2>&1 ||
        { echo "| $trajectory | $size | $seed | failed | | | | |"; continue; }
      "$semap" eval traj --gt "$seq/groundtruth.txt" --est "$out/trajectory.txt" --json \
        "$out/ate.json" > /dev/null 2>&1 || true
      /usr/bin/python3 - "$out" "$trajectory" "$size" "$seed" "$frames" <<'PY'
import json, os, sys
out, trajectory, size, seed, frames = sys.argv[1:]
r = json.load(open(os.path.join(out, "report.json")))
lost = r["state_counts"].get("lost", 0)
ate = "-"
try:
    e = json.load(open(os.path.join(out, "ate.json")))
    ate = f"{100 * e['ate_rmse_m'] / e['ground_truth_length_m']:.2f} %"
except (OSError, KeyError, ValueError):
    pass
print(f"| {trajectory} | {size} | {seed} | {r['tracked']}/{frames} | {lost} |"
      f" {r['relocalisations']} | {r['resets']} | {ate} |")
PY
    done
  done
done
