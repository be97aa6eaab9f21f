#!/usr/bin/env bash
# Formats every C++ file in place with the repository's .clang-format.
set -euo pipefail
cd "$(dirname "$0")/.."
find server tests fuzz -name '*.h' -o -name '*.cpp' | xargs clang-format -i
