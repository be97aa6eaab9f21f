#!/usr/bin/env bash
# Installs what semap needs, builds it, and runs every test (C++ unit and integration
# tests, the viewer's unit tests, the real server on loopback, headless Chromium, the style
# check) through CTest. Options: --sanitize address,undefined|thread runs the suite on a
# sanitizer build instead; further arguments go to ctest (e.g. -R scan).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_args=()
if [ "${1:-}" = "--sanitize" ]; then build_args=(--sanitize "$2"); shift 2; fi
"$here/scripts/install-deps.sh"
"$here/scripts/build.sh" "${build_args[@]}"
case "${build_args[1]:-}" in
  "") build_dir="$here/build" ;;
  thread) build_dir="$here/build-tsan" ;;
  *) build_dir="$here/build-asan" ;;
esac
cd "$build_dir"
ctest --output-on-failure --timeout 900 "$@"
