#!/usr/bin/env bash
# semap's default model (models/semap-deeplab-camvid) on the 233 CamVid test frames, measured
# the way the README reports it: `semap segment` with no --model, then `semap eval labels`.
# The bounds sit a little under the published scores (models/semap-deeplab-camvid/README.md)
# so that a rebuild on another machine (OpenCV's float summation order) does not flake.
# Usage: model_test.sh PATH/TO/semap
set -uo pipefail
semap=$1
source "$(dirname "$0")/lib.sh"

min_pixel_avg=0.82
min_class_avg=0.69
camvid="$(shared_dir)/data/camvid"
require_shared "CamVid's test split" "$camvid/test"

expect_exit 0 "segment the CamVid test split with the default model" -- \
  "$semap" segment -q --classes camvid11 "$camvid/test" -o "$tmp/seg"
expect_contains "$out" "semap-deeplab-camvid" "segment names the default model"
expect_exit 0 "eval labels" -- "$semap" eval labels --gt "$camvid/testannot" --pred "$tmp/seg" \
  --classes camvid11 --json "$tmp/eval.json"
expect_contains "$out" "233 images" "all 233 test frames were compared"
echo "$out"
scores=$(/usr/bin/python3 -c '
import json, sys
m = json.load(open(sys.argv[1]))
print(m["pixel_avg"], m["class_avg"])' "$tmp/eval.json")
read -r pixel_avg class_avg <<<"$scores"
echo "pixel average $pixel_avg, class average $class_avg"
awk -v v="$pixel_avg" -v min="$min_pixel_avg" 'BEGIN { exit !(v >= min) }' && pass ||
  fail "pixel average $pixel_avg below $min_pixel_avg"
awk -v v="$class_avg" -v min="$min_class_avg" 'BEGIN { exit !(v >= min) }' && pass ||
  fail "class average $class_avg below $min_class_avg"
finish
