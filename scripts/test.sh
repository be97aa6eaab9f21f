#!/usr/bin/env bash
# Installs what semap needs, builds it, and runs every test through CTest: C++ unit and
# integration tests, the viewer's unit tests, the real server on loopback, headless
# Chromium, the style check. The suite runs on the release build, then on an
# AddressSanitizer + UndefinedBehaviorSanitizer build; its threaded part (tests/CMakeLists.txt)
# on a ThreadSanitizer build; then every libFuzzer harness (fuzz/) replays its corpus and
# fuzzes for SEMAP_FUZZ_SECONDS (30) on a clang build.
#
# Usage: scripts/test.sh [--fast | --sanitize address,undefined|thread | --fuzz] [ctest arguments]
#   --fast       only the release build
#   --sanitize   only that sanitizer build
#   --fuzz       only the fuzzing build
# e.g. scripts/test.sh --fast -R scan
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
variants=("" "address,undefined" "thread" "fuzz")
case "${1:-}" in
  --fast) variants=(""); shift ;;
  --sanitize) variants=("$2"); shift 2 ;;
  --fuzz) variants=("fuzz"); shift ;;
esac

"$here/scripts/install-deps.sh"
for sanitize in "${variants[@]}"; do
  case "$sanitize" in
    "") build_dir="$here/build" ;;
    thread) build_dir="$here/build-tsan" ;;
    fuzz) build_dir="$here/build-fuzz" ;;
    *) build_dir="$here/build-asan" ;;
  esac
  echo "== tests on the ${sanitize:-release} build ($build_dir)"
  if [ "$sanitize" = fuzz ]; then
    "$here/scripts/build.sh" --fuzz
    # One harness per core: each runs single-threaded for a fixed time.
    (cd "$build_dir" && ctest --output-on-failure -j "$(nproc)" "$@")
    continue
  elif [ "$sanitize" = thread ]; then
    "$here/scripts/build.sh" --sanitize thread
    # A report stops the process (the server and its workers too: the environment is
    # inherited); the suppressions cover uninstrumented system libraries only.
    export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$here/tests/tsan.supp"
  elif [ -n "$sanitize" ]; then
    "$here/scripts/build.sh" --sanitize "$sanitize"
  else
    "$here/scripts/build.sh"
  fi
  (cd "$build_dir" && ctest --output-on-failure --timeout 900 "$@")
done
