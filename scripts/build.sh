#!/usr/bin/env bash
# Configures and builds semap (C++ with CMake + Ninja) and the viewer (Vite).
# Usage: scripts/build.sh [--sanitize address,undefined|thread | --fuzz] [--build-dir DIR] [--debug]
# The build goes to build/ (build-asan/ or build-tsan/ with --sanitize, build-fuzz/ with
# --fuzz: the libFuzzer harnesses of fuzz/, built by clang) unless --build-dir.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
sanitize=""
fuzz=false
build_dir=""
build_type=Release
while [ $# -gt 0 ]; do
  case "$1" in
    --sanitize) sanitize="$2"; shift 2 ;;
    --fuzz) fuzz=true; shift ;;
    --build-dir) build_dir="$2"; shift 2 ;;
    --debug) build_type=Debug; shift ;;
    *) echo "build.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [ -z "$build_dir" ] && $fuzz; then
  build_dir="$here/build-fuzz"
elif [ -z "$build_dir" ]; then
  case "$sanitize" in
    "") build_dir="$here/build" ;;
    thread) build_dir="$here/build-tsan" ;;
    *) build_dir="$here/build-asan" ;;
  esac
fi
# Sanitized builds keep optimisation but add debug information for readable reports.
{ [ -n "$sanitize" ] || $fuzz; } && build_type=RelWithDebInfo
configure=(-DCMAKE_BUILD_TYPE="$build_type" -DSEMAP_SANITIZE="$sanitize")
# libFuzzer comes with clang; the fuzzing build instruments everything with it. The
# sanitizer builds use clang too: they build in half GCC's time here, and clang's
# UndefinedBehaviorSanitizer checks more (vptr, function).
$fuzz && configure+=(-DSEMAP_FUZZ=ON)
{ [ -n "$sanitize" ] || $fuzz; } && configure+=(-DCMAKE_CXX_COMPILER=clang++)

cmake -S "$here" -B "$build_dir" -G Ninja "${configure[@]}" > "$build_dir.configure.log" 2>&1 \
  || { cat "$build_dir.configure.log"; exit 1; }
cmake --build "$build_dir"
$fuzz && exit 0  # no viewer in the fuzzing build

if [ -d "$here/web/node_modules" ]; then
  (cd "$here/web" && npm run --silent build > /dev/null)
  echo "build.sh: viewer built into web/dist"
else
  echo "build.sh: web/node_modules missing; run scripts/install-deps.sh to build the viewer" >&2
  exit 1
fi
