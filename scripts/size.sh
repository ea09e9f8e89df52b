#!/usr/bin/env bash
# pdecore's size per cross target and per module (text, data, bss in bytes), the linked
# Cortex-M4F measurement image's flash and RAM (build/cross/cortex-m4f/measure.elf, when
# built), and the worst call chain of every public function on the Cortex-M targets
# (scripts/stack.py).
#   size.sh TARGET...
set -eu
sizer() {
  case "$1" in
    cortex-*) echo arm-none-eabi-size ;;
    rv32*) echo riscv64-unknown-elf-size ;;
    aarch64*) echo aarch64-linux-gnu-size ;;
    *) echo size ;;
  esac
}

echo "pdecore library per target, bytes"
printf '%-16s %10s %8s %8s\n' target text data bss
for t in "$@"; do
  $(sizer "$t") -t "build/cross/$t/libpdecore.a" |
    awk -v t="$t" '/\(TOTALS\)/ {printf "%-16s %10d %8d %8d\n", t, $1, $2, $3}'
done

echo
echo "pdecore per module, text bytes (pdecore has no mutable global state: data+bss, where"
echo "shown, is a table of constant pointers that aarch64's position-independent code keeps"
echo "in .data.rel.ro, read-only once relocated)"
{
  for t in "$@"; do
    $(sizer "$t") "build/cross/$t/libpdecore.a" |
      awk -v t="$t" 'NR > 1 {sub(/ \(ex .*\)$/, "", $0); m = $6; sub(/\.o$/, "", m); print t, m, $1, $2 + $3}'
  done
} | awk -v targets="$*" '
  { text[$2, $1] = $3; other[$2] += $4; mods[$2] = 1 }
  END {
    n = split(targets, ts, " ")
    printf "%-18s", "module"
    for (i = 1; i <= n; i++) printf " %14s", ts[i]
    printf "\n"
    for (m in mods) order[++k] = m
    for (i = 1; i <= k; i++) for (j = i + 1; j <= k; j++) if (order[j] < order[i]) { s = order[i]; order[i] = order[j]; order[j] = s }
    for (i = 1; i <= k; i++) {
      printf "%-18s", order[i]
      for (j = 1; j <= n; j++) printf " %14d", text[order[i], ts[j]]
      if (other[order[i]] != 0) printf "  data+bss %d", other[order[i]]
      printf "\n"
    }
  }'

elf=build/cross/cortex-m4f/measure.elf
echo
if [ -f "$elf" ]; then
  echo "the linked measurement image ($elf: pdecore, the driver, newlib), bytes"
  # symbol $1's field $2 (1: value, 2: size) as a number
  sym() { echo $(( 16#$(arm-none-eabi-nm -S "$elf" | awk -v n="$1" -v f="$2" '$NF == n {print $f; exit}') )); }
  arena=$(sym arena 2) flash_len=$(sym __flash_len 1)
  stack=$(( $(sym __stack_top 1) - $(sym __stack_limit 1) ))
  arm-none-eabi-size -A "$elf" | awk -v arena="${arena:-0}" -v fl="$flash_len" -v st="$stack" '
    $1 == ".text" || $1 == ".ARM.exidx" || $1 == ".data" { flash += $2 }
    $1 == ".data" { data = $2 }
    $1 == ".bss" { bss = $2 }
    END {
      printf "  flash %d of %d (code, read-only and initialised data)\n", flash, fl
      printf "  RAM   %d of 4194304 reserved: .bss %d (of it the measurement arena %d), the stack region %d\n",
             bss + st, bss, arena, st
      printf "        (make test-cortex-m prints what one run used: its arena and stack high-water marks)\n"
    }'
else
  echo "the linked measurement image: $elf not built (make test-cortex-m builds it)"
fi

echo
scripts/stack.py build/cross cortex-m0plus cortex-m4f
