#!/usr/bin/env bash
# Self-calibration against the renderer's camera: for each trajectory, field of view and k1,
# a synthetic sequence is rendered, mapped by `semap slam --calib self` and by `semap slam`
# with the true calib.json; prints the estimate, its error and both maps' ATE (markdown).
# Usage: scripts/bench/self_calibration.sh [WIDTHxHEIGHT=640x480] [FRAMES=300] [WORKDIR]
#        CASES="handheld:60:0 driving:60:0 ..." (trajectory:fov:k1) overrides the default set.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
semap=${SEMAP:-$root/build/semap}
size=${1:-640x480}
frames=${2:-300}
work=${3:-${TMPDIR:-/tmp}/semap-self-calibration}
# k1 as strong as OpenCV's model draws each field of view without folding back in the image.
cases=${CASES:-"handheld:45:0 handheld:60:0 handheld:75:0 handheld:90:0 handheld:45:-0.3
  handheld:60:-0.25 handheld:75:-0.14 handheld:90:-0.08 driving:45:0 driving:60:0 driving:75:-0.14
  driving:90:0"}
mkdir -p "$work"

ate() {  # ate GT EST: ATE as a share of the path, %
  "$semap" eval traj --gt "$1" --est "$2" --json - 2>/dev/null | /usr/bin/python3 -c '
import json, sys
e = json.load(sys.stdin)
print("%.3f" % (100 * e["ate_rmse_m"] / e["ground_truth_length_m"]))' || echo "-"
}

echo "| trajectory | fov | k1 | estimate | fx error | k1 error | seconds | ATE self / true calib |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for c in $cases; do
  IFS=: read -r trajectory fov k1 <<< "$c"
  scene=indoor; [[ $trajectory == driving ]] && scene=outdoor
  seq=$work/${trajectory}_${fov}_${k1}_$size
  [[ -f $seq/groundtruth.txt ]] || "$semap" synth --scene $scene --trajectory "$trajectory" \
    --frames "$frames" --width "${size%x*}" --height "${size#*x}" --fov "$fov" \
    --distortion "$k1" --no-video -q -o "$seq" > /dev/null
  "$semap" slam "$seq" --calib self -q -o "$seq.self" 2> "$seq.self.log" > /dev/null
  "$semap" slam "$seq" -q -o "$seq.true" 2> /dev/null > /dev/null
  self_ate=$(ate "$seq/groundtruth.txt" "$seq.self/trajectory.txt")
  true_ate=$(ate "$seq/groundtruth.txt" "$seq.true/trajectory.txt")
  /usr/bin/python3 - "$seq" "$trajectory" "$fov" "$k1" "$self_ate" "$true_ate" <<'PY'
import json, sys
seq, trajectory, fov, k1, self_ate, true_ate = sys.argv[1:]
truth = json.load(open(f"{seq}/calib.json"))
s = json.load(open(f"{seq}.self/report.json"))["calibration"]["self_calibration"]
if s["estimated"]:
    est = f"{s['fov_deg']:.1f} +- {s['fov_std_deg']:.1f} deg, k1 {s['camera']['distortion'][0]:.3f}"
    fx = f"{100 * (s['camera']['fx'] / truth['fx'] - 1):+.2f} %"
    dk = f"{s['camera']['distortion'][0] - float(k1):+.3f}"
else:
    est, fx, dk = f"kept the guess: {s['reason']}", "-", "-"
print(f"| {trajectory} | {fov} | {k1} | {est} | {fx} | {dk} | {s['seconds']:.1f} |"
      f" {self_ate} % / {true_ate} % |")
PY
done
