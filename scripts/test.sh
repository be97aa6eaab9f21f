#!/usr/bin/env bash
# Installs what semap needs, builds it, and runs every test through CTest: C++ unit and
# integration tests, the viewer's unit tests, the real server on loopback, headless
# Chromium, the style check. The suite runs on the release build, then on an
# AddressSanitizer + UndefinedBehaviorSanitizer build, which also replays every libFuzzer
# harness's corpus (fuzz/) and fuzzes each for SEMAP_FUZZ_SECONDS (20); its threaded part
# (tests/CMakeLists.txt) runs on a ThreadSanitizer build.
#
# Usage: scripts/test.sh [--fast | --sanitize address,undefined|thread | --fuzz] [ctest arguments]
#   --fast       only the release build
#   --sanitize   only that sanitizer build (address,undefined: its suite and the fuzzers)
#   --fuzz       only the fuzzers (on the address,undefined build)
# e.g. scripts/test.sh --fast -R scan
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
variants=("" "address,undefined" "thread")
mode=all  # the suite on each build, then the fuzzers on the address,undefined one
case "${1:-}" in
  --fast) variants=(""); shift ;;
  --sanitize) variants=("$2"); shift 2 ;;
  --fuzz) variants=("address,undefined"); mode=fuzz; shift ;;
esac
# CTest arguments pick tests of the suite, or with --fuzz of the fuzzers.
if [ $# -gt 0 ] && [ "$mode" = all ]; then mode=suite; fi

"$here/scripts/install-deps.sh"
for sanitize in "${variants[@]}"; do
  case "$sanitize" in
    "") build_dir="$here/build" ;;
    thread) build_dir="$here/build-tsan" ;;
    *) build_dir="$here/build-asan" ;;
  esac
  # Each header says how long the run has taken so far (CI shows only the log's tail).
  echo "== building the ${sanitize:-release} build ($build_dir) at ${SECONDS} s"
  "$here/scripts/build.sh" ${sanitize:+--sanitize "$sanitize"}
  echo "== tests on the ${sanitize:-release} build ($build_dir) at ${SECONDS} s"
  preload=${LD_PRELOAD:-}
  if [ "$sanitize" = address,undefined ]; then
    # Mesa's lavapipe allocates once per process (under pthread_once, while devices are
    # enumerated) and the Vulkan loader unloads it at exit: LeakSanitizer then sees the
    # allocation unreferenced and fails the process (seen with mesa 22.3.6-1+deb12u2 on 2
    # cores). Loaded up front, the driver stays loaded and its pointer reachable; semap's own
    # leaks are still reported.
    lavapipe=$(ls /usr/lib/*/libvulkan_lvp.so 2>/dev/null | head -1 || true)
    [ -n "$lavapipe" ] && preload="$lavapipe${preload:+:$preload}"
  fi
  if [ "$sanitize" = thread ]; then
    # A report stops the process (the server and its workers too: the environment is
    # inherited); the suppressions cover uninstrumented system libraries only.
    export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$here/tests/tsan.supp"
  fi
  if [ "$mode" != fuzz ]; then
    # One test per core; the few that time things or load both cores run alone (RUN_SERIAL).
    (cd "$build_dir" && LD_PRELOAD="$preload" ctest --output-on-failure --timeout 900 \
      -j "$(nproc)" -LE fuzz "$@")
  fi
  if [ "$mode" != suite ] && [ "$sanitize" = address,undefined ]; then
    echo "== fuzzing ($build_dir) at ${SECONDS} s"
    # One harness per core: each runs single-threaded for a fixed time.
    (cd "$build_dir" && ctest --output-on-failure -j "$(nproc)" -L fuzz "$@")
  fi
done
