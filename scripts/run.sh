#!/usr/bin/env bash
# Installs what semap needs, builds the executable and the viewer (not the test suites), and
# starts `semap serve` on http://localhost:8080 with a local data directory (./data) and its
# built-in demo session. Extra arguments go to `semap serve`.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/install-deps.sh"
"$here/scripts/build.sh" --target semap
cd "$here"
exec "$here/build/semap" serve "$@"
