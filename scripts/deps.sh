#!/usr/bin/env bash
# Installs the Debian packages WoundScan's build and tests need, when any is missing.
# Called by make (target `deps`); quiet and quick when everything is there.
set -euo pipefail
pkgs=(
  build-essential pkg-config
  libcmocka-dev libcjson-dev libpng-dev libsqlite3-dev
  gcc-arm-none-eabi libnewlib-arm-none-eabi gcc-riscv64-unknown-elf
  gcc-aarch64-linux-gnu libc6-dev-arm64-cross
  qemu-system-arm qemu-user
  clang libclang-rt-14-dev valgrind
)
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
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
