#!/usr/bin/env bash
# Installs what semap needs, builds it, and starts `semap serve` on http://localhost:8080
# with a local data directory (./data). Extra arguments go to `semap serve`.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/install-deps.sh"
"$here/scripts/build.sh"
cd "$here"
exec "$here/build/semap" serve "$@"
