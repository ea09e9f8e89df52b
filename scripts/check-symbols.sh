#!/usr/bin/env bash
# pdecore's standing rules, checked on the cross builds:
#  1. no cross build references the heap, stdio or files;
#  2. the fixed-point objects (*_fx.o) of the Cortex-M0+ build call no software
#     floating-point routine (__aeabi_f*, __aeabi_d*, __aeabi_*2f, __aeabi_*2d);
#  3. pdecore's sources include only freestanding headers and pdecore's own.
# Usage: check-symbols.sh CROSS_DIR [FX_OBJECT...]
set -u
dir="$1"; shift
bad=0
forbidden='^(malloc|free|calloc|realloc|printf|fprintf|sprintf|snprintf|vprintf|puts|putchar|fopen|fclose|fread|fwrite|fputs|fputc|fgets|fflush|open|close|read|write|stdin|stdout|stderr|_impure_ptr|__sF|__stdio.*)$'
for lib in "$dir"/*/libpdecore.a; do
  nmtool=nm
  case "$lib" in
    *cortex-*) nmtool=arm-none-eabi-nm ;;
    *rv32*) nmtool=riscv64-unknown-elf-nm ;;
    *aarch64*) nmtool=aarch64-linux-gnu-nm ;;
  esac
  hits=$($nmtool -u "$lib" 2>/dev/null | awk '{print $NF}' | grep -E "$forbidden" | sort -u)
  if [ -n "$hits" ]; then
    echo "check-symbols: $lib references $(echo $hits)"
    bad=1
  fi
done
m0="$dir/cortex-m0plus/libpdecore.a"
for obj in "$@"; do
  hits=$(arm-none-eabi-nm -u "$m0" 2>/dev/null | awk -v o="$obj" '/^$/ {next} /:$/ {cur=$1; sub(":$","",cur); next} cur==o {print $NF}' \
         | grep -E '^__aeabi_(f|d)|^__aeabi_.*2(f|d)$' | sort -u)
  if [ -n "$hits" ]; then
    echo "check-symbols: fixed-point $obj calls soft-float routines: $(echo $hits)"
    bad=1
  fi
done
inc=$(grep -rhoE '#include\s*<[^>]+>' pdecore | sed -E 's/.*<([^>]+)>/\1/' | sort -u \
      | grep -vxE 'stdint\.h|stddef\.h|stdbool\.h|limits\.h|float\.h')
if [ -n "$inc" ]; then
  echo "check-symbols: pdecore includes non-freestanding headers: $(echo $inc)"
  bad=1
fi
up=$(grep -rnE '#include\s*["<](\.\./)*(hal|firmware|host-sim)/' pdecore)
if [ -n "$up" ]; then
  echo "check-symbols: pdecore includes hal, firmware or host-sim: $up"
  bad=1
fi
if [ "$bad" -eq 0 ]; then
  echo "check-symbols: pdecore cross builds are heap-, stdio- and soft-float-clean ($# fixed-point objects checked)"
fi
exit $bad
