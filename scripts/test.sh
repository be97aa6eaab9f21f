#!/usr/bin/env bash
# Installs what semap needs, builds it, and runs every test through CTest: C++ unit and
# integration tests, the viewer's unit tests, the real server on loopback, headless
# Chromium, the style check. The suite runs twice: on the release build, then on an
# AddressSanitizer + UndefinedBehaviorSanitizer build.
#
# Usage: scripts/test.sh [--fast | --sanitize address,undefined|thread] [ctest arguments]
#   --fast       only the release build
#   --sanitize   only that sanitizer build
# e.g. scripts/test.sh --fast -R scan
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
variants=("" "address,undefined")
case "${1:-}" in
  --fast) variants=(""); shift ;;
  --sanitize) variants=("$2"); shift 2 ;;
esac

"$here/scripts/install-deps.sh"
for sanitize in "${variants[@]}"; do
  case "$sanitize" in
    "") build_dir="$here/build" ;;
    thread) build_dir="$here/build-tsan" ;;
    *) build_dir="$here/build-asan" ;;
  esac
  echo "== tests on the ${sanitize:-release} build ($build_dir)"
  if [ -n "$sanitize" ]; then
    "$here/scripts/build.sh" --sanitize "$sanitize"
  else
    "$here/scripts/build.sh"
  fi
  (cd "$build_dir" && ctest --output-on-failure --timeout 900 "$@")
done
