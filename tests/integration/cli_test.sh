#!/usr/bin/env bash
# The `semap` command line: version, help, exit codes for bad usage, `devices`, `bench`.
# Usage: cli_test.sh PATH/TO/semap
set -uo pipefail
semap=$1
source "$(dirname "$0")/lib.sh"

expect_exit 0 "--version" -- "$semap" --version
expect_contains "$out" "0." "--version prints the version"
version=$out
for cmd in serve map slam calibrate synth segment crf eval "eval traj" "eval depth" "eval labels" "eval map" bench "bench segment" "bench map" "bench serve" worker devices; do
  expect_exit 0 "$cmd --help" -- "$semap" $cmd --help
  expect_exit 0 "$cmd --version" -- "$semap" $cmd --version
  expect_contains "$out" "$version" "$cmd --version"
done
expect_exit 0 "bench scan --help" -- "$semap" bench scan --help
expect_contains "$out" "--n" "bench scan --help lists --n"

# Bad usage: one clear message, exit code 2.
expect_exit 2 "no command" -- "$semap"
expect_exit 2 "unknown command" -- "$semap" frobnicate
expect_exit 2 "unknown flag" -- "$semap" serve --frobnicate
expect_contains "$err" "frobnicate" "unknown flag is named"
expect_exit 2 "port out of range" -- "$semap" serve --port 70000
expect_exit 2 "port not a number" -- "$semap" serve --port eighty
expect_exit 2 "bad bench type" -- "$semap" bench scan --type f64
expect_exit 2 "bench without kernel" -- "$semap" bench
# A missing required option is a usage error (exit 2) that names the option.
expect_exit 2 "map without an output" -- "$semap" map clip.mp4
expect_contains "$err" "--output is required" "map asks for its output"

# devices: text and JSON; lavapipe is installed by the set-up, so it is always listed.
expect_exit 0 "devices" -- "$semap" devices
expect_contains "$out" "llvmpipe" "devices lists lavapipe"
expect_contains "$out" "semap uses device" "devices says which one is picked"
expect_exit 0 "devices --json" -- "$semap" devices --json
expect_contains "$out" '"max_storage_buffer_range"' "devices --json has limits"
expect_exit 0 "devices --device llvmpipe" -- "$semap" devices --device llvmpipe
expect_exit 1 "devices --device with no match" -- "$semap" devices --device no-such-gpu
expect_contains "$err" "no-such-gpu" "a failed selector is named"
SEMAP_VK_DEVICE=no-such-gpu expect_exit 1 "SEMAP_VK_DEVICE is honoured" -- "$semap" bench scan --n 10

# bench: JSON with GPU time, CPU reference time, their ratio, and a correct result.
for type in u32 f32; do
  expect_exit 0 "bench scan $type" -- "$semap" bench scan --n 3000000 --repeat 2 --type $type
  for key in '"gpu_ms"' '"cpu_reference_ms"' '"ratio_cpu_over_gpu"' '"correct": true' '"chunks"'; do
    expect_contains "$out" "$key" "bench scan $type prints $key"
  done
done
expect_exit 0 "bench reduce max" -- "$semap" bench reduce --n 1000000 --op max --repeat 1
expect_contains "$out" '"correct": true' "bench reduce is correct"

# synth: a small sequence in the TUM layout, then its own ground truth through eval.
seq="$tmp/seq"
expect_exit 0 "synth" -- "$semap" synth --frames 8 --width 160 --height 120 -q -o "$seq"
expect_contains "$out" '"frames": 8' "synth reports the frames"
for f in rgb.txt depth.txt groundtruth.txt calib.json classes.json sequence.json rgb/000007.png \
         depth/000007.png labels/000007.png; do
  [ -f "$seq/$f" ] && pass || fail "synth wrote $f"
done
[ -f "$seq/video.mp4" ] || [ -f "$seq/video.avi" ] && pass || fail "synth wrote a video"
# Rendered again from its sequence.json's options: the same sequence, file for file.
expect_exit 0 "synth again from sequence.json" -- "$semap" synth --options "$seq/sequence.json" -q -o "$tmp/seq-again"
for f in rgb/000007.png depth/000007.png labels/000007.png groundtruth.txt calib.json; do
  cmp -s "$seq/$f" "$tmp/seq-again/$f" && pass || fail "synth from sequence.json wrote another $f"
done
expect_exit 0 "synth --print-options with a flag over the file" -- "$semap" synth --options "$seq/sequence.json" --fov 90 --print-options
expect_exit 0 "synth's printed options" -- /usr/bin/python3 -c "
import json, sys
o = json.loads(sys.argv[1])
assert o['frames'] == 8 and o['camera']['width'] == 160 and o['camera']['height'] == 120, o
assert abs(o['camera']['fx'] - 80) < 1e-9, 'a 90-degree field of view over 160 px is fx = 80'
assert o['render']['supersampling'] == 2 and 'accuracy' in o['cnn'], o" "$out"
printf '{"camera": {"fov": 90}}' > "$tmp/synth-typo.json"
expect_exit 2 "synth with an unknown option in the file" -- "$semap" synth --options "$tmp/synth-typo.json" --print-options
expect_contains "$err" "camera.fov: unknown option" "the unknown synth option is named"
# A lens with distortion: rendered through it, written to calib.json for every command to read.
expect_exit 0 "synth with lens distortion" -- "$semap" synth --frames 2 --width 160 --height 120 --fov 80 --distortion -0.2,0.05 --no-video -q -o "$tmp/seq-lens"
expect_exit 0 "calib.json has the distortion" -- /usr/bin/python3 -c "
import json, sys
c = json.load(open(sys.argv[1]))
assert c['distortion'] == [-0.2, 0.05, 0.0, 0.0, 0.0], c
assert abs(c['fx'] - 80 / 0.8390996311772800) < 1e-9, c  # 80 px over tan(40 degrees)" "$tmp/seq-lens/calib.json"
expect_exit 2 "synth with six distortion coefficients" -- "$semap" synth --distortion 1,2,3,4,5,6 -o "$tmp/x"
expect_exit 2 "synth with a distortion that is not a number" -- "$semap" synth --distortion barrel -o "$tmp/x"
expect_exit 2 "synth unknown scene" -- "$semap" synth --scene moon -o "$tmp/x"
expect_exit 2 "synth unknown trajectory" -- "$semap" synth --trajectory teleport -o "$tmp/x"
expect_exit 2 "synth zero frames" -- "$semap" synth --frames 0 -o "$tmp/x"
expect_exit 2 "synth without output" -- "$semap" synth --frames 3
expect_exit 1 "synth into a non-empty directory" -- "$semap" synth --frames 2 -q -o "$seq"
expect_contains "$err" "not empty" "synth names the problem"
expect_exit 1 "synth into an unwritable place" -- "$semap" synth --frames 2 -q -o /proc/semap-no
expect_exit 1 "synth driving indoors" -- "$semap" synth --trajectory driving --frames 2 -q -o "$tmp/y"
expect_contains "$err" "outdoor" "driving indoors is explained"

# eval: a trajectory against itself is exact; labels against themselves are perfect.
expect_exit 0 "eval traj" -- "$semap" eval traj --gt "$seq/groundtruth.txt" --est "$seq/groundtruth.txt" --json "$tmp/ate.json"
expect_contains "$out" "ATE  rmse 0.000000" "eval traj of the ground truth itself"
expect_contains "$(cat "$tmp/ate.json")" '"ate_rmse_m"' "eval traj writes JSON"
expect_exit 0 "eval labels" -- "$semap" eval labels --gt "$seq/labels" --pred "$seq/labels" --classes nyu13
expect_contains "$out" "pixel average  100.0%" "eval labels of the ground truth itself"
expect_exit 1 "eval labels without matches" -- "$semap" eval labels --gt "$seq/labels" --pred "$seq/rgb" --classes nyu13
expect_exit 1 "eval labels unknown class set" -- "$semap" eval labels --gt "$seq/labels" --pred "$seq/labels" --classes coco
printf '1 2 3\n' > "$tmp/broken.txt"
expect_exit 1 "eval traj of a broken file" -- "$semap" eval traj --gt "$tmp/broken.txt" --est "$seq/groundtruth.txt"
expect_contains "$err" "broken.txt:1:" "eval traj names the file and line"
expect_exit 2 "eval traj missing file" -- "$semap" eval traj --gt /no/such --est "$seq/groundtruth.txt"

# segment: ENet (weights from the shared folder) on three CamVid frames, then eval.
camvid="$(shared_dir)/data/camvid"
enet="$(shared_dir)/models/enet-cityscapes/enet-model.net"
if [ -d "$camvid/test" ] && [ -f "$enet" ]; then
  mkdir -p "$tmp/frames"
  for f in $(ls "$camvid/test" | head -3); do cp "$camvid/test/$f" "$tmp/frames/"; done
  expect_exit 0 "segment" -- "$semap" segment --model enet-cityscapes --classes camvid11 -q --scores "$tmp/frames" -o "$tmp/seg"
  first=$(ls "$tmp/frames" | head -1); stem=${first%.*}
  for f in "$stem.png" "${stem}_overlay.jpg" "$stem.npy"; do
    [ -f "$tmp/seg/$f" ] && pass || fail "segment wrote $f"
  done
  expect_exit 0 "eval labels of segment output" -- "$semap" eval labels --gt "$camvid/testannot" --pred "$tmp/seg" --classes camvid11
  expect_contains "$out" "3 images" "eval found the three predictions"
else
  missing_shared "CamVid's test frames or ENet's weights" "$camvid/test, $enet" || true
fi
expect_exit 1 "segment with an unknown model" -- "$semap" segment --model no-such-model "$seq/rgb" -o "$tmp/s2"
expect_contains "$err" "no model 'no-such-model'" "unknown model is named"
expect_exit 1 "segment into an unknown class set" -- "$semap" segment --classes nyu13 "$seq/rgb" -o "$tmp/s3"
expect_contains "$err" "cannot produce class set 'nyu13'" "impossible class set is explained"
expect_exit 1 "segment a missing image" -- "$semap" segment /no/such.png -o "$tmp/s4"

# The executable leaves OpenCV's imgcodecs and videoio (some 260 libraries to load at every
# start) to the media plugin beside it (server/core/media.h).
needed=$(readelf -d "$semap" | grep NEEDED)
if grep -qE "imgcodecs|videoio" <<< "$needed"; then
  fail "semap links imgcodecs or videoio itself: $(grep -oE 'libopencv_(imgcodecs|videoio)[^]]*' <<< "$needed" | tr '\n' ' ')"
else
  pass
fi
[ -f "$(dirname "$semap")/libsemap_media.so" ] && pass || fail "no media plugin beside semap"

# crf: an ASCII PLY of two noisy planes through the CRF; the output keeps the points and order.
awk 'BEGIN { srand(3); n = 2000;
  print "ply"; print "format ascii 1.0"; print "comment two planes"; print "element vertex " n;
  print "property float x"; print "property float y"; print "property float z";
  print "property float nx"; print "property float ny"; print "property float nz";
  print "property float prob_0"; print "property float prob_1"; print "end_header";
  for (i = 0; i < n; i++) { f = i % 2; a = rand(); p = (rand() < 0.7) ? 0.8 : 0.3; if (!f) p = 1 - p;
    if (f) print a, rand(), 0, 0, 0, 1, p, 1 - p; else print a, 0, rand(), 0, 1, 0, p, 1 - p } }' > "$tmp/planes.ply"
expect_exit 0 "crf" -- "$semap" crf "$tmp/planes.ply" -o "$tmp/planes_crf.ply"
expect_contains "$out" '"points": 2000' "crf reports the points"
header=$(head -c 600 "$tmp/planes_crf.ply" | tr -d "\\000")
for p in "element vertex 2000" "property uchar label" "property float confidence" "property float q_1" \
         "property float prob_0" "format binary_little_endian"; do
  expect_contains "$header" "$p" "crf output header has '$p'"
done
# --device auto (the default) takes the C++ path on lavapipe, a CPU implementation of Vulkan;
# a device named runs there, and labels the planes as the C++ path does.
expect_contains "$out" '"on_cpu": true' "crf on lavapipe takes the C++ path by itself"
expect_contains "$out" 'a CPU implementation of Vulkan' "crf says why it took the C++ path"
expect_exit 0 "crf --device llvmpipe" -- "$semap" crf "$tmp/planes.ply" -o "$tmp/planes_lvp.ply" --device llvmpipe
expect_contains "$out" '"on_cpu": false' "crf runs on the device it is given"
labels() { /usr/bin/python3 -c "
import sys
d = open(sys.argv[1], 'rb').read(); end = d.index(b'end_header\\n') + 11
# x y z nx ny nz prob_0 prob_1 (floats), label (uchar), confidence q_0 q_1 (floats): 45 bytes
print(bytes(d[end + 32 + r * 45] for r in range(2000)).hex())" "$1"; }
[ "$(labels "$tmp/planes_crf.ply")" = "$(labels "$tmp/planes_lvp.ply")" ] && pass ||
  fail "the C++ path and the device label the planes differently"
expect_exit 0 "crf --device cpu" -- "$semap" crf "$tmp/planes.ply" -o "$tmp/planes_cpu.ply" --device cpu
expect_contains "$out" '"device": "C++ on all cores (asked for)"' "crf --device cpu"
expect_exit 0 "crf --reference" -- "$semap" crf "$tmp/planes.ply" -o "$tmp/planes_ref.ply" --reference
expect_contains "$out" '"device": "C++ reference"' "crf --reference"
# Without a usable Vulkan device (no driver for the loader to find), the C++ path runs and says
# so; a device asked for by name must be there.
expect_exit 0 "crf without a Vulkan device" -- env VK_ICD_FILENAMES=/nonexistent.json \
  "$semap" crf "$tmp/planes.ply" -o "$tmp/planes_none.ply"
expect_contains "$out" '"device": "C++ on all cores (no Vulkan device' "crf names the C++ path"
cmp -s "$tmp/planes_none.ply" "$tmp/planes_cpu.ply" && pass ||
  fail "the C++ path without a device is not the --device cpu one"
expect_exit 1 "crf on a named device that is not there" -- env VK_ICD_FILENAMES=/nonexistent.json \
  "$semap" crf "$tmp/planes.ply" -o "$tmp/x.ply" --device llvmpipe
expect_exit 1 "crf on a device named by SEMAP_VK_DEVICE that is not there" -- \
  env VK_ICD_FILENAMES=/nonexistent.json SEMAP_VK_DEVICE=llvmpipe \
  "$semap" crf "$tmp/planes.ply" -o "$tmp/x.ply"
printf '{"iterations": 2, "normalisation": "after", "max_neighbours": 0}' > "$tmp/crf.json"
expect_exit 0 "crf --options" -- "$semap" crf "$tmp/planes.ply" -o "$tmp/planes2.ply" --options "$tmp/crf.json"
expect_contains "$out" '"iterations": 2' "crf uses the options file"
printf '{"iteratons": 2}' > "$tmp/bad.json"
expect_exit 1 "crf unknown option key" -- "$semap" crf "$tmp/planes.ply" -o "$tmp/x.ply" --options "$tmp/bad.json"
expect_contains "$err" "iteratons: unknown option" "crf names the unknown key"
sed 's/property float prob_1/property float other/' "$tmp/planes.ply" > "$tmp/noprob.ply"
expect_exit 1 "crf with one probability column" -- "$semap" crf "$tmp/noprob.ply" -o "$tmp/x.ply"
expect_contains "$err" "prob_0 .. prob_{M-1}" "crf explains the missing columns"
awk 'NR == 14 { $7 = 0.9; $8 = 0.9 } { print }' "$tmp/planes.ply" > "$tmp/badsum.ply"
expect_exit 1 "crf rows not summing to 1" -- "$semap" crf "$tmp/badsum.ply" -o "$tmp/x.ply"
expect_contains "$err" "sum to" "crf names the bad row"
awk 'NR == 14 { $1 = "nan" } { print }' "$tmp/planes.ply" > "$tmp/nan.ply"
expect_exit 1 "crf with a NaN" -- "$semap" crf "$tmp/nan.ply" -o "$tmp/x.ply"
printf 'not a ply\n' > "$tmp/garbage.ply"
expect_exit 1 "crf on garbage" -- "$semap" crf "$tmp/garbage.ply" -o "$tmp/x.ply"
expect_contains "$err" "not a PLY file" "crf names the garbage"

# calibrate: a rendered board clip to a calib.json that semap reads; a clip without one fails.
expect_exit 0 "synth a board clip" -- "$semap" synth --scene board --trajectory board --frames 30 --width 320 --height 240 --fov 70 --distortion -0.2 --no-video -q -o "$tmp/board"
expect_exit 0 "calibrate from the board clip" -- "$semap" calibrate "$tmp/board/rgb" --board 9x7 --square 0.04 -q -o "$tmp/board-calib.json"
expect_contains "$out" '"rms_px"' "calibrate prints the reprojection error"
expect_contains "$(cat "$tmp/board-calib.json")" '"distortion"' "calibrate writes the lens distortion"
expect_exit 0 "slam reads the calibrated camera" -- "$semap" slam "$tmp/board/rgb" --calib "$tmp/board-calib.json" --max-frames 2 -q -o "$tmp/board-slam"
expect_exit 1 "calibrate a clip without the board" -- "$semap" calibrate "$seq/rgb" --board 9x7 -q -o "$tmp/x.json"
expect_contains "$err" "found in 0 of" "calibrate says the board was not found"
expect_exit 2 "calibrate with a malformed board" -- "$semap" calibrate "$seq/rgb" --board 9by7 -o "$tmp/x.json"
# ChArUco: the rendered board's 10x8 squares with 4x4 markers; the camera is the renderer's. Every
# frame: at 320 x 240 the markers are small, and the 8 boards of every third frame leave the
# focal length 15 % off.
expect_exit 0 "synth a ChArUco clip" -- "$semap" synth --scene charuco --trajectory board --frames 30 --width 320 --height 240 --fov 70 --no-video -q -o "$tmp/charuco"
expect_exit 0 "calibrate from the ChArUco clip" -- "$semap" calibrate "$tmp/charuco/rgb" --charuco 10x8 --square 0.04 --marker 0.03 --every 1 -q -o "$tmp/charuco-calib.json"
/usr/bin/python3 - "$tmp/charuco-calib.json" "$tmp/charuco/calib.json" <<'PY' || fail "ChArUco focal length within 1 % of the renderer's"
import json, sys
est, truth = (json.load(open(p)) for p in sys.argv[1:])
assert abs(est["fx"] - truth["fx"]) < 0.01 * truth["fx"], (est["fx"], truth["fx"])
PY
expect_exit 1 "ChArUco with another dictionary finds no board" -- "$semap" calibrate "$tmp/charuco/rgb" --charuco 10x8 --square 0.04 --dictionary 6X6_250 -q -o "$tmp/x.json"
expect_contains "$err" "ChArUco board 10x8 was found in 0 of 30" "calibrate names the board it looked for"
expect_exit 2 "calibrate with an unknown dictionary" -- "$semap" calibrate "$tmp/charuco/rgb" --charuco 10x8 --dictionary 9X9 -o "$tmp/x.json"
expect_contains "$err" "unknown ArUco dictionary '9X9'" "the unknown dictionary is named"
expect_exit 2 "--board and --charuco together" -- "$semap" calibrate "$tmp/charuco/rgb" --charuco 10x8 --board 9x7 -o "$tmp/x.json"

# slam: a small synthetic sequence end to end, then inputs that must fail in one clear line.
sseq="$tmp/slam-seq"
expect_exit 0 "synth for slam" -- "$semap" synth --frames 60 --width 320 --height 240 --fov 62.7 -q -o "$sseq"
expect_exit 0 "slam on a synthetic folder" -- "$semap" slam "$sseq" -q -o "$tmp/slam"
for f in trajectory.txt keyframes.txt points.ply report.json; do
  [ -s "$tmp/slam/$f" ] && pass || fail "slam wrote $f"
done
expect_contains "$(cat "$tmp/slam/report.json")" '"states"' "slam report has per-frame states"
# Repeated from its report's options (every SLAM option, not only the flags' few), a run is
# the same run: a file source is deterministic.
printf '{"initialiser": {"min_track_survival": 0.25}}' > "$tmp/slam-options.json"
expect_exit 0 "slam with an options file" -- "$semap" slam "$sseq" --options "$tmp/slam-options.json" --no-loop-closure -q -o "$tmp/slam-opts"
expect_exit 0 "slam again from that run's report" -- "$semap" slam "$sseq" --options "$tmp/slam-opts/report.json" -q -o "$tmp/slam-opts-again"
cmp -s "$tmp/slam-opts/trajectory.txt" "$tmp/slam-opts-again/trajectory.txt" && pass || fail "slam from its report.json gave another trajectory"
expect_exit 0 "slam's printed options" -- /usr/bin/python3 -c "
import json, sys
o = json.load(open(sys.argv[1]))['options']
assert o['initialiser']['min_track_survival'] == 0.25 and o['optimiser']['loop_closure'] is False, o" "$tmp/slam-opts-again/report.json"
printf '{"tracker": {"levels": 3}}' > "$tmp/slam-typo.json"
expect_exit 2 "slam with an unknown option in the file" -- "$semap" slam "$sseq" --options "$tmp/slam-typo.json" -o "$tmp/x"
expect_contains "$err" "tracker.levels: unknown option" "the unknown slam option is named"
# --calib self estimates the camera from the video even beside a calib.json; 8 frames are too
# few views, so it keeps the 60-degree guess and says why, in the report and on stderr.
expect_exit 0 "slam with self-calibration asked for" -- "$semap" slam "$seq" --calib self -q -o "$tmp/slam-self"
expect_contains "$(cat "$tmp/slam-self/report.json")" '"self_calibration"' "the report holds the self-calibration"
expect_contains "$err" "self-calibration failed: too short" "a clip too short to calibrate keeps the guess, saying why"
expect_contains "$(head -c 300 "$tmp/slam/points.ply" | tr -d "\\000")" "property uchar red" "slam points are coloured PLY"
expect_exit 0 "eval traj of the slam output" -- "$semap" eval traj --gt "$sseq/groundtruth.txt" --est "$tmp/slam/trajectory.txt"
expect_exit 0 "eval depth of the slam output" -- "$semap" eval depth "$tmp/slam" --gt "$sseq" --json "$tmp/depth.json"
expect_contains "$out" "scale drift (last / first)" "eval depth prints the scale drift"
expect_contains "$(cat "$tmp/depth.json")" '"within_5_percent"' "eval depth writes JSON"
mkdir -p "$tmp/empty"
expect_exit 1 "eval depth without depth images" -- "$semap" eval depth "$tmp/slam" --gt "$tmp/empty"
expect_contains "$err" "depth.txt" "eval depth names the missing depth list"
expect_exit 1 "eval depth of a directory that is not a slam output" -- "$semap" eval depth "$sseq" --gt "$sseq"
expect_contains "$err" "report.json" "eval depth names the missing report"
video=$(ls "$sseq"/video.* | head -1)
expect_exit 0 "slam on the synthetic video" -- "$semap" slam "$video" -q --max-frames 30 -o "$tmp/slam-video"
expect_contains "$out" '"frames": 30' "slam reads the video's frames"
mkdir -p "$tmp/empty"
printf 'not a video\n' > "$tmp/fake.mp4"
printf '{"width": 320, "height": 240, "fx": -100, "fy": 100, "cx": 160, "cy": 120}' > "$tmp/negative.json"
printf '{"width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240}' > "$tmp/wrongsize.json"
expect_exit 1 "slam on a non-video file" -- "$semap" slam "$tmp/fake.mp4" -q -o "$tmp/x"
expect_contains "$err" "not a video" "slam names a non-video file"
expect_exit 1 "slam on a folder without images" -- "$semap" slam "$tmp/empty" -q -o "$tmp/x"
expect_contains "$err" "without images" "slam names an empty folder"
expect_exit 1 "slam with a negative focal length" -- "$semap" slam "$sseq" --calib "$tmp/negative.json" -q -o "$tmp/x"
expect_contains "$err" "focal" "slam names the bad focal length"
expect_exit 1 "slam with the wrong image size" -- "$semap" slam "$sseq" --calib "$tmp/wrongsize.json" -q -o "$tmp/x"
expect_contains "$err" "640x480" "slam names the size mismatch"
expect_exit 1 "slam with an unknown preset" -- "$semap" slam "$sseq" --calib tum-fr9 -q -o "$tmp/x"
expect_exit 2 "slam with a negative bundle window" -- "$semap" slam "$sseq" --bundle-window -1 -q -o "$tmp/x"
expect_exit 1 "slam on a missing input" -- "$semap" slam "$tmp/no-such-file.mp4" -q -o "$tmp/x"
[ "$(printf '%s' "$err" | grep -c .)" -eq 1 ] && pass || fail "slam reports a bad input in one line: $err"
expect_exit 0 "bench slam" -- "$semap" bench slam "$sseq" --max-frames 40
for key in '"tracking_only_fps"' '"whole_slam_fps"' '"whole_slam_fps_without_bundle"' '"frames": 40' \
           '"peak_memory_mb"' '"ate_percent_of_path"' '"pairs": 40'; do
  expect_contains "$out" "$key" "bench slam prints $key"
done
expect_exit 0 "bench slam against a given ground truth" -- "$semap" bench slam "$sseq" \
  --max-frames 20 --gt "$sseq/groundtruth.txt"
expect_contains "$out" '"pairs": 20' "bench slam --gt associates the frames it ran"

# map: the same sequence through the whole pipeline (simulated CNN picked up by itself).
expect_exit 0 "map on a synthetic folder" -- "$semap" map "$sseq" -q -o "$tmp/map"
for f in map.ply map.drc trajectory.txt keyframes.txt report.json eval.json; do
  [ -s "$tmp/map/$f" ] && pass || fail "map wrote $f"
done
header=$(head -c 1200 "$tmp/map/map.ply" | tr -d "\\000")
for p in "format binary_little_endian" "property uchar label" "property float confidence" \
         "property uchar crf_label" "property float crf_confidence" "property int keyframe" \
         "comment class 0 "; do
  expect_contains "$header" "$p" "map.ply header has '$p'"
done
for key in '"single"' '"fused"' '"crf"' '"pixel_avg"' '"class_avg"' '"miou"' '"per_class"'; do
  expect_contains "$(cat "$tmp/map/eval.json")" "$key" "eval.json has $key"
done
expect_contains "$(cat "$tmp/map/report.json")" '"segmenter"' "map report names the segmenter"
[ -s "$tmp/map/keyframes.json" ] && ls "$tmp/map/keyframes/"*.png > /dev/null && pass ||
  fail "map wrote keyframes.json and keyframes/*.png"
pixels=$(sed -n 's/^  "pixels": \([0-9]*\),*$/\1/p' "$tmp/map/eval.json")
[ -n "$pixels" ] && pass || fail "eval.json has a pixel count"
expect_exit 0 "eval map recomputes the table" -- "$semap" eval map "$tmp/map" --gt "$sseq" -q
expect_contains "$out" "\"pixels\": $pixels" "eval map finds the same $pixels pixels"
expect_exit 1 "eval map without labels" -- "$semap" eval map "$tmp/map" --gt "$tmp/empty" -q
expect_exit 1 "eval map of a non-map" -- "$semap" eval map "$tmp/empty" --gt "$sseq" -q
expect_contains "$err" "keyframes.json" "eval map names the missing file"
# Debian's own decoder reads the Draco file back to as many points as the PLY holds.
expect_exit 0 "draco_decoder reads map.drc" -- draco_decoder -i "$tmp/map/map.drc" -o "$tmp/map/decoded.ply"
ply_points=$(head -c 600 "$tmp/map/map.ply" | tr -d "\\000" | sed -n 's/^element vertex //p')
drc_points=$(head -c 600 "$tmp/map/decoded.ply" | tr -d "\\000" | sed -n 's/^element vertex //p')
[ -n "$ply_points" ] && [ "$ply_points" = "$drc_points" ] && pass ||
  fail "map.drc decodes to $drc_points points, map.ply has $ply_points"
# A clip too short for a first keyframe: an empty map, said in the report, and no crash.
expect_exit 0 "map of a clip too short for a keyframe" -- "$semap" map "$seq" --max-frames 3 -q -o "$tmp/short"
expect_contains "$(cat "$tmp/short/report.json" 2>/dev/null)" "the map is empty" "an empty map is reported"
[ -f "$tmp/short/map.ply" ] && [ ! -f "$tmp/short/map.drc" ] && pass || fail "an empty map has map.ply and no map.drc"
# meshio (another project's PLY reader) loads map.ply with its labels.
expect_exit 0 "meshio reads map.ply" -- /usr/bin/python3 -c "
import meshio, sys
m = meshio.read(sys.argv[1])
print(len(m.points), *sorted(m.point_data))" "$tmp/map/map.ply"
expect_contains "$out" "$ply_points " "meshio sees every point"
expect_contains "$out" "crf_label" "meshio sees the CRF labels"
expect_exit 0 "map again" -- "$semap" map "$sseq" -q -o "$tmp/map-again"
cmp -s "$tmp/map/map.ply" "$tmp/map-again/map.ply" && cmp -s "$tmp/map/map.drc" "$tmp/map-again/map.drc" &&
  pass || fail "the same input gives the same map.ply and map.drc"
expect_exit 0 "map with a periodic CRF" -- "$semap" map "$sseq" -q --crf periodic --crf-every 1 -o "$tmp/map-periodic"
expect_contains "$(cat "$tmp/map-periodic/report.json")" '"crf": "periodic"' "map reports the CRF schedule"
expect_contains "$(cat "$tmp/map-periodic/report.json")" '"points_per_run"' "map reports the points of each CRF run"
for stage in segmentation fusion keyframe_to_map crf; do
  expect_contains "$(cat "$tmp/map-periodic/report.json")" "\"$stage\": {" "map reports the latency of $stage"
done
expect_contains "$(cat "$tmp/map-periodic/report.json")" '"p90_ms"' "map reports latency percentiles"
expect_exit 2 "map with an unknown CRF region" -- "$semap" map "$sseq" --crf periodic --crf-region some -o "$tmp/x"
# Options: report.json holds every one of them, and a run repeated from it is the same run.
expect_exit 0 "map repeated from its report.json" -- "$semap" map --options "$tmp/map-periodic/report.json" -q -o "$tmp/map-repeat"
for f in map.ply map.drc trajectory.txt keyframes.txt points.ply eval.json; do
  cmp -s "$tmp/map-periodic/$f" "$tmp/map-repeat/$f" && pass || fail "the repeated run wrote another $f"
done
expect_exit 0 "print the options of a report" -- "$semap" map --options "$tmp/map-periodic/report.json" --print-options
expect_exit 0 "the options are the report's" -- /usr/bin/python3 -c "
import json, sys
printed, report = json.loads(sys.argv[1]), json.load(open(sys.argv[2]))
assert printed == report['options'], 'the printed options differ from the report'
assert printed['crf'] == 'periodic' and printed['crf_every'] == 1
assert printed['run']['slam']['depth']['stereo']['max_search_length_px'] > 0" "$out" "$tmp/map-periodic/report.json"
expect_exit 0 "a flag overrides the options file" -- "$semap" map --options "$tmp/map-periodic/report.json" --crf-every 4 --print-options
expect_contains "$out" '"crf_every": 4,' "the flag given with --options wins"
printf '{"run": {"slam": {"trackr": {}}}}' > "$tmp/typo.json"
expect_exit 2 "map with an unknown option in the file" -- "$semap" map --options "$tmp/typo.json" --print-options
expect_contains "$err" "run.slam.trackr: unknown option" "the unknown option is named with its path"
printf '{"motion": {"sigmas": "three"}}' > "$tmp/wrong-type.json"
expect_exit 2 "map with an option of the wrong type" -- "$semap" map --options "$tmp/wrong-type.json" --print-options
expect_contains "$err" "motion.sigmas: expected a number" "the wrong type is named"
printf '{"run": {"slam": {"tracker": {"brightness_prior": -1}}}}' > "$tmp/negative-prior.json"
expect_exit 2 "map with a negative brightness prior" -- "$semap" map --options "$tmp/negative-prior.json" --print-options
expect_contains "$err" "brightness_prior must be a number >= 0" "the bad prior is named"
expect_exit 0 "map without the CRF" -- "$semap" map "$sseq" -q --crf off --max-frames 30 -o "$tmp/map-nocrf"
expect_contains "$(cat "$tmp/map-nocrf/report.json")" '"ran": false' "map --crf off skips the CRF"
expect_exit 1 "map on a non-video file" -- "$semap" map "$tmp/fake.mp4" -q -o "$tmp/x"
expect_contains "$err" "not a video" "map names a non-video file"
expect_exit 1 "map --simulated without labels" -- "$semap" map "$tmp/empty" --simulated -q -o "$tmp/x"
expect_contains "$err" "labels" "map names the missing labels"
expect_exit 2 "map with an unknown CRF schedule" -- "$semap" map "$sseq" --crf sometimes -o "$tmp/x"
# A damaged input leaves the map of what came before, with a warning: an unreadable image in
# the middle of a folder, a video cut off half-way (its index at the front, so it opens).
cp -r "$sseq" "$tmp/damaged-seq"
printf 'garbage' > "$tmp/damaged-seq/rgb/000030.png"
expect_exit 0 "map on a folder with a broken image" -- "$semap" map "$tmp/damaged-seq" -q -o "$tmp/map-damaged"
expect_contains "$out" "failed after 30 frames" "map warns about the broken image"
expect_contains "$out" '"frames": 30' "map keeps the frames before it"
ffmpeg -loglevel error -y -i "$video" -c copy -movflags +faststart "$tmp/faststart.mp4"
size=$(stat -c %s "$tmp/faststart.mp4")
head -c $((size * 6 / 10)) "$tmp/faststart.mp4" > "$tmp/cut.mp4"
expect_exit 0 "map on a cut-off video" -- "$semap" map "$tmp/cut.mp4" --calib "$sseq/calib.json" -q -o "$tmp/map-cut"
expect_contains "$out" "frames (truncated or damaged)" "map warns about the cut-off video"
expect_exit 0 "bench map" -- "$semap" bench map "$sseq" --max-frames 40 --crf off
for key in '"end_to_end_fps"' '"slam_alone_fps"' '"fusion_ms_per_keyframe"' '"frames": 40'; do
  expect_contains "$out" "$key" "bench map prints $key"
done

# serve's options: printed whole, read back unchanged, a flag given too wins, the token never
# printed, unknown keys and bad values refused naming their path (serve_test.sh starts a
# server from such a file).
expect_exit 0 "serve --print-options" -- "$semap" serve --print-options --token secret-token --worker-hours 2
printf '%s\n' "$out" > "$tmp/serve.json"
expect_exit 0 "the serve options have every part" -- /usr/bin/python3 -c "
import json, sys
o = json.load(open(sys.argv[1]))
assert o['server']['port'] == 8080 and o['server']['client_limits']['request_burst'] == 200, o
assert o['sessions']['demo'] is True and o['sessions']['worker']['memory_bytes'] == 16 << 30, o
assert o['sessions']['worker']['max_seconds'] == 7200, 'the --worker-hours flag'
assert 'token' not in json.dumps(o) and 'secret-token' not in json.dumps(o), 'the token is printed'
" "$tmp/serve.json"
expect_exit 0 "serve options read back" -- "$semap" serve --options "$tmp/serve.json" --print-options
[ "$out" = "$(cat "$tmp/serve.json")" ] && pass || fail "serve --options changed the options it read"
expect_exit 0 "a serve flag overrides the options file" -- "$semap" serve --options "$tmp/serve.json" --port 9000 --no-demo --print-options
expect_contains "$out" '"port": 9000,' "the serve flag given with --options wins"
expect_contains "$out" '"demo": false,' "the serve flag given with --options wins"
printf '{"server": {"client_limits": {"burst": 3}}}' > "$tmp/serve-typo.json"
expect_exit 2 "serve with an unknown option in the file" -- "$semap" serve --options "$tmp/serve-typo.json" --print-options
expect_contains "$err" "server.client_limits.burst: unknown option" "the unknown serve option is named"
printf '{"server": {"io_threads": 0}}' > "$tmp/serve-bad.json"
expect_exit 2 "serve with a bad value in the file" -- "$semap" serve --options "$tmp/serve-bad.json" --print-options
expect_contains "$err" "io_threads" "the bad serve value is named"
printf '{"server": {"port": 70000}}' > "$tmp/serve-range.json"
expect_exit 2 "serve with a port out of range in the file" -- "$semap" serve --options "$tmp/serve-range.json" --print-options
expect_contains "$err" "server.port: integer out of range" "the port's range is checked"

# The server under subscribers, small: every subscriber must end with the whole map.
expect_exit 0 "bench serve" -- "$semap" bench serve --subscribers 4 --frames 60
expect_contains "$out" '"subscribers_with_the_whole_map": 4' "bench serve: every subscriber got the map"
expect_contains "$out" '"slowdown"' "bench serve prints the slowdown"

# The worker's probe: what the server runs on an upload.
expect_exit 0 "worker --probe" -- "$semap" worker --probe "$video"
expect_contains "$out" '"frames":' "worker --probe prints the frame count"
head -c 5000 /dev/urandom > "$tmp/noise.mp4"
expect_exit 1 "worker --probe noise" -- "$semap" worker --probe "$tmp/noise.mp4"

finish
