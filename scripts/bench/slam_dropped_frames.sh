#!/usr/bin/env bash
# SLAM on clips that lose frames before the tracker sees them (a live camera on a loaded
# machine, a variable frame rate): each `semap synth` clip is mapped whole, and as TUM folders
# keeping a random share of its frames after the first twelve (the timestamps stay the
# clip's), and with a gap of 40 frames after frame 25. Prints a markdown table: frames kept,
# frames with a pose, map resets and the ATE (Sim3, cm).
# Usage: scripts/bench/slam_dropped_frames.sh [SEEDS="1 2 3"]
#        [TRAJECTORIES="handheld driving"] [KEEP="0.3 0.5"] [FRAMES=150] [WORKDIR]
# SEMAP=BINARY maps with another build (e.g. one before a change, in the same run).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
semap=${SEMAP:-$root/build/semap}
seeds=${1:-"1 2 3"}
trajectories=${2:-"handheld driving"}
keeps=${3:-"0.3 0.5"}
frames=${4:-150}
work=${5:-${TMPDIR:-/tmp}/semap-slam-dropped}
mkdir -p "$work"

echo "| trajectory | seed | frames kept | with a pose | resets | ATE |"
echo "| --- | --- | --- | --- | --- | --- |"
for trajectory in $trajectories; do
  scene=indoor
  [[ $trajectory == driving ]] && scene=outdoor
  for seed in $seeds; do
    seq=$work/${trajectory}_s${seed}_f$frames
    [[ -f $seq/groundtruth.txt ]] || "$semap" synth --scene "$scene" --trajectory "$trajectory" \
      --frames "$frames" --seed "$seed" --width 320 --height 240 --no-video -o "$seq" -q \
      > /dev/null
    for keep in all $keeps gap; do
      clip=$seq.$keep
      /usr/bin/python3 - "$seq" "$clip" "$keep" "$seed" <<'PY'
import os, random, sys
seq, clip, keep, seed = sys.argv[1:]
rows = [line for line in open(os.path.join(seq, "rgb.txt")) if not line.startswith("#")]
rng = random.Random(int(seed))
if keep == "all":
    kept = rows
elif keep == "gap":
    kept = [r for i, r in enumerate(rows) if i < 25 or i >= 65]
else:
    kept = [r for i, r in enumerate(rows) if i < 12 or rng.random() < float(keep)]
os.makedirs(clip, exist_ok=True)
for name in ("calib.json", "groundtruth.txt", "rgb"):
    link = os.path.join(clip, name)
    if not os.path.lexists(link):
        os.symlink(os.path.join(seq, name), link)
with open(os.path.join(clip, "rgb.txt"), "w") as f:
    f.writelines(kept)
PY
      out=$clip.slam
      rm -rf "$out"
      "$semap" slam "$clip" -o "$out" -q > /dev/null 2>&1 ||
        { echo "| $trajectory | $seed | $keep | failed | | |"; continue; }
      "$semap" eval traj --gt "$seq/groundtruth.txt" --est "$out/trajectory.txt" --align sim3 \
        --json "$out/ate.json" > /dev/null 2>&1 || true
      /usr/bin/python3 - "$clip" "$out" "$trajectory" "$seed" "$keep" <<'PY'
import json, os, sys
clip, out, trajectory, seed, keep = sys.argv[1:]
kept = sum(1 for _ in open(os.path.join(clip, "rgb.txt")))
r = json.load(open(os.path.join(out, "report.json")))
ate = "-"
try:
    ate = f"{100 * json.load(open(os.path.join(out, 'ate.json')))['ate_rmse_m']:.2f} cm"
except (OSError, KeyError, ValueError):
    pass
print(f"| {trajectory} | {seed} | {keep}: {kept} | {r['tracked']} | {r['resets']} | {ate} |")
PY
    done
  done
done
