#!/usr/bin/env bash
# Installs everything semap needs to build, test and run, on Debian 12, as root.
# Idempotent and non-interactive: a second run changes nothing and takes seconds.
# Usage: scripts/install-deps.sh            (Debian packages, then `npm ci` in web/)
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
export DEBIAN_FRONTEND=noninteractive

sudo_if_needed() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git ccache clang clang-format libclang-rt-14-dev
  # core maths and vision
  libeigen3-dev libopencv-dev libceres-dev
  # PNG frames inflated fast (server/core/png_decoder.h)
  libdeflate-dev
  # server, storage, formats
  libboost-dev libboost-system-dev nlohmann-json3-dev libcli11-dev libsqlite3-dev
  libprotobuf-dev protobuf-compiler libdraco-dev draco
  # Vulkan compute: loader, headers, lavapipe, shader compiler, validation
  libvulkan-dev mesa-vulkan-drivers glslang-tools spirv-tools vulkan-validationlayers vulkan-tools
  # video decoding for OpenCV's videoio (FFmpeg backend) and test clips
  ffmpeg
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev curl
  # real test sequences for SLAM (ViSP's cube and Castle-simu)
  visp-images-data
  # another project's PLY reader, to check that semap's PLY files load elsewhere, and OpenCV's
  # Python bindings for the independent map evaluation (tests/integration/project_map.py)
  python3-meshio python3-opencv
  # web viewer build and browser tests; a reverse proxy in front of the server
  chromium nginx
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
# Node.js: keep a newer one the machine already has; otherwise take Debian's.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)

if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  sudo_if_needed apt-get update -qq
  sudo_if_needed apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: Debian packages present"
fi

if [ -f "$here/web/package-lock.json" ]; then
  # npm ci is skipped when node_modules already matches the lockfile.
  stamp="$here/web/node_modules/.semap-lock-sha1"
  want=$(sha1sum "$here/web/package-lock.json" | cut -d' ' -f1)
  if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    (cd "$here/web" && npm ci --no-audit --no-fund --loglevel=error)
    echo "$want" > "$stamp"
  else
    echo "install-deps: web/node_modules matches the lockfile"
  fi
fi
