#!/usr/bin/env bash
# Installs the Debian packages WoundScan's build and tests need, when any is missing.
# Called by make (target `deps`); quiet and quick when everything is there.
set -euo pipefail
pkgs=(
  build-essential pkg-config
  libcmocka-dev libcjson-dev libpng-dev libsqlite3-dev libfreetype-dev fonts-dejavu-core
  python3-jsonschema libcamera-dev libdrm-dev
  gcc-arm-none-eabi libnewlib-arm-none-eabi gcc-riscv64-unknown-elf
  gcc-aarch64-linux-gnu libc6-dev-arm64-cross
  qemu-system-arm qemu-user
  clang libclang-rt-14-dev valgrind
  # the whole firmware for the handheld's aarch64 Linux SoC (make test-aarch64): the
  # hosted modules' libraries from Debian's multiarch (arm64 beside the host's)
  libcjson-dev:arm64 libpng-dev:arm64 libsqlite3-dev:arm64 zlib1g-dev:arm64 libfreetype-dev:arm64
)
# optional, not installed by default (CI need not have it): OpenCV's contrib modules for
# tools/opencv_peer.cpp, make bench's side-by-side peer (built only when pkg-config finds
# opencv4). DEPS_OPENCV=1 scripts/deps.sh installs it.
if [ "${DEPS_OPENCV:-0}" = 1 ]; then
  pkgs+=(libopencv-dev libopencv-contrib-dev)
fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "deps: installing ${missing[*]}" >&2
if [ "$(id -u)" -ne 0 ]; then
  sudo=sudo
else
  sudo=
fi
export DEBIAN_FRONTEND=noninteractive
# the :arm64 packages need the architecture in dpkg's list (and its package lists)
if ! { dpkg --print-architecture; dpkg --print-foreign-architectures; } | grep -qx arm64; then
  $sudo dpkg --add-architecture arm64
fi
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
