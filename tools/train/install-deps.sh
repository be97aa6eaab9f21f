#!/usr/bin/env bash
# Installs the training recipe's Python packages from Debian 12 (PyTorch 1.13, ONNX 1.12,
# OpenCV 4.6). Offline tooling: the server, its build and its tests do not need them.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
packages=(python3-torch python3-onnx python3-opencv python3-numpy)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && { echo "train/install-deps: packages present"; exit 0; }
run() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }
run apt-get update -qq
run apt-get install -y -qq --no-install-recommends "${missing[@]}"
