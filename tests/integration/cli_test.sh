#!/usr/bin/env bash
# The `semap` command line: version, help, exit codes for bad usage, `devices`, `bench`.
# Usage: cli_test.sh PATH/TO/semap
set -uo pipefail
semap=$1
source "$(dirname "$0")/lib.sh"

expect_exit 0 "--version" -- "$semap" --version
expect_contains "$out" "0." "--version prints the version"
version=$out
for cmd in serve map slam synth segment crf eval bench devices; do
  expect_exit 0 "$cmd --help" -- "$semap" "$cmd" --help
  expect_exit 0 "$cmd --version" -- "$semap" "$cmd" --version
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
# A command not built yet says so and fails (exit 1), rather than pretending.
expect_exit 1 "planned command" -- "$semap" map clip.mp4
expect_contains "$err" "not available" "planned command explains itself"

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

finish
