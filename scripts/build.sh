#!/usr/bin/env bash
# Configures and builds semap (C++ with CMake + Ninja) and the viewer (Vite).
# Usage: scripts/build.sh [--sanitize address,undefined|thread] [--build-dir DIR] [--debug]
#                         [--target T]...
# --target builds only those CMake targets (run.sh: the executable), not the test suites.
# The build goes to build/ (build-asan/ or build-tsan/ with --sanitize) unless --build-dir.
# The address,undefined build also holds the libFuzzer harnesses of fuzz/.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
sanitize=""
build_dir=""
build_type=Release
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --sanitize) sanitize="$2"; shift 2 ;;
    --build-dir) build_dir="$2"; shift 2 ;;
    --debug) build_type=Debug; shift ;;
    --target) targets+=(--target "$2"); shift 2 ;;
    *) echo "build.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [ -z "$build_dir" ]; then
  case "$sanitize" in
    "") build_dir="$here/build" ;;
    thread) build_dir="$here/build-tsan" ;;
    *) build_dir="$here/build-asan" ;;
  esac
fi
configure=(-DSEMAP_SANITIZE="$sanitize")
if [ -n "$sanitize" ]; then
  # The sanitizer builds use clang: they build in half GCC's time here, clang's
  # UndefinedBehaviorSanitizer checks more (vptr, function), and libFuzzer comes with it.
  # They keep optimisation; line tables are all a report needs (full debug information
  # made every compile and link a fifth slower).
  [ "$build_type" = Release ] && build_type=RelWithDebInfo
  configure+=(-DCMAKE_CXX_COMPILER=clang++
              "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG")
  [ "$sanitize" = address,undefined ] && configure+=(-DSEMAP_FUZZ=ON)
fi
configure+=(-DCMAKE_BUILD_TYPE="$build_type")

cmake -S "$here" -B "$build_dir" -G Ninja "${configure[@]}" > "$build_dir.configure.log" 2>&1 \
  || { cat "$build_dir.configure.log"; exit 1; }
cmake --build "$build_dir" "${targets[@]}"

if [ -d "$here/web/node_modules" ]; then
  (cd "$here/web" && npm run --silent build > /dev/null)
  echo "build.sh: viewer built into web/dist"
else
  echo "build.sh: web/node_modules missing; run scripts/install-deps.sh to build the viewer" >&2
  exit 1
fi
