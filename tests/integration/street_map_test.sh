#!/usr/bin/env bash
# The real-street benchmark (../shared/data/camvid/seq15hz: 50 labelled frames of CamVid's
# 0016E5 drive) mapped with the default model and evaluated on every labelled frame. Checks
# that `semap eval map` agrees with an independent projection (project_map.py), that the map
# covers the frames, and that the labels and the geometry's ceiling do not fall below today's
# (a regression floor a little under the measured figures in docs; the paper's gain over the
# single frame is not reached on this sequence: docs/notes/real-street.md says why).
# Usage: street_map_test.sh PATH/TO/semap
set -uo pipefail
semap=$1
here=$(dirname "$0")
source "$here/lib.sh"

sequence="$(shared_dir)/data/camvid/seq15hz"
require_shared "the CamVid sequence" "$sequence/images"
# The intrinsics are not published: a 60-degree horizontal field of view.
cat > "$tmp/calib.json" <<'JSON'
{"width": 480, "height": 360, "fx": 415.7, "fy": 415.7, "cx": 240, "cy": 180, "distortion": []}
JSON
expect_exit 0 "map the street with ground truth" -- "$semap" map -q "$sequence/images" \
  --calib "$tmp/calib.json" --classes camvid11 --gt "$sequence/labels" -o "$tmp/map"
expect_exit 0 "eval map recomputes eval.json" -- "$semap" eval map -q "$tmp/map" --gt "$sequence/labels"
expect_exit 0 "the single frames, segmented apart" -- \
  "$semap" segment -q --classes camvid11 "$sequence/images" -o "$tmp/seg"
expect_exit 0 "an independent projection" -- \
  /usr/bin/python3 "$here/project_map.py" "$tmp/map" "$sequence/labels" "$tmp/seg"
independent=$out
echo "independent: $independent"
/usr/bin/python3 - "$tmp/map/eval.json" "$independent" <<'PY' && pass || fail "see above"
import json, sys
e = json.load(open(sys.argv[1]))
ind = json.loads(sys.argv[2])
print(f"eval map: {e['frames']} frames ({e['keyframes']} keyframes), {e['pixels']} pixels;"
      f" single {e['single']['pixel_avg']:.4f} / {e['single']['class_avg']:.4f},"
      f" fused {e['fused']['pixel_avg']:.4f} / {e['fused']['class_avg']:.4f},"
      f" crf {e['crf']['pixel_avg']:.4f} / {e['crf']['class_avg']:.4f},"
      f" ceiling {e['ceiling']['pixel_avg']:.4f} / {e['ceiling']['class_avg']:.4f}")
problems = []
if e["frames"] != 50: problems.append(f"{e['frames']} of 50 labelled frames evaluated")
if e["pixels"] != ind["pixels"]: problems.append(f"pixels {e['pixels']} != {ind['pixels']}")
for layer in ("fused", "crf"):
    if abs(e[layer]["pixel_avg"] - ind[f"{layer}_pixel_avg"]) > 1e-9:
        problems.append(f"{layer} pixel average differs from the independent one")
# The ceiling finds each point's own pixel by projecting it through its keyframe's pose as
# keyframes.json writes it: a point at a pixel's edge may round the other way (a few pixels).
if abs(e["ceiling"]["pixel_avg"] - ind["ceiling_pixel_avg"]) * e["pixels"] > 5:
    problems.append("ceiling pixel average differs from the independent one")
# `semap segment` runs the CNN on the whole 480x360 frame, the evaluation on the 480x352
# frame SLAM saw: the network's input differs, so the single row agrees only closely.
if abs(e["single"]["pixel_avg"] - ind["single_pixel_avg"]) > 0.003:
    problems.append("single pixel average far from the independent one")
if e["pixels"] < 2_100_000: problems.append(f"coverage fell to {e['pixels']} pixels")
if e["crf"]["pixel_avg"] < 0.875: problems.append("CRF pixel average below 87.5 %")
if e["crf"]["class_avg"] < 0.59: problems.append("CRF class average below 59 %")
# The geometry's own floor: labelled with the truth, the map's points give 91.0 / 74.6 today.
if e["ceiling"]["pixel_avg"] < 0.90: problems.append("ceiling pixel average below 90 %")
if e["ceiling"]["class_avg"] < 0.73: problems.append("ceiling class average below 73 %")
print("\n".join(problems))
sys.exit(1 if problems else 0)
PY
finish
