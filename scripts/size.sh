#!/usr/bin/env bash
# pdecore's code and data size per cross target (text, data, bss in bytes).
set -eu
printf '%-16s %10s %8s %8s\n' target text data bss
for t in "$@"; do
  lib=build/cross/$t/libpdecore.a
  case "$t" in
    cortex-*) sz=arm-none-eabi-size ;;
    rv32*) sz=riscv64-unknown-elf-size ;;
    aarch64*) sz=aarch64-linux-gnu-size ;;
    *) sz=size ;;
  esac
  $sz -t "$lib" | awk -v t="$t" '/\(TOTALS\)/ {printf "%-16s %10d %8d %8d\n", t, $1, $2, $3}'
done
