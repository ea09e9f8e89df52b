#!/usr/bin/env bash
# `make install`: stages pdecore (library, headers, pkg-config files), the programs and
# their man pages under $DESTDIR$PREFIX. Called by the Makefile with everything built:
#   scripts/install.sh BUILD_DIR PROGRAMS... -- TARGET:CFLAGS...
# Environment: PREFIX (default /usr/local), DESTDIR (default empty).
#   lib/libpdecore.a, lib/pkgconfig/pdecore.pc           the host library (double)
#   lib/<target>/libpdecore.a, lib/<target>/pkgconfig/pdecore.pc
#                                                        each other build that exists
#   include/pdecore/*.h                                  the headers
#   bin/<program>, share/man/man1/<program>.1            the programs and their pages
#   lib/libwoundscan-libcamera.so                        the libcamera shim, when built
#                                                        (the programs load it from ../lib)
# The .pc files locate the tree from their own place (${pcfiledir}), so a staged tree
# (DESTDIR) and an installed one work alike.
set -euo pipefail
b=$1
shift
progs=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
  progs+=("$1")
  shift
done
[ $# -gt 0 ] && shift
prefix=${PREFIX:-/usr/local}
root="${DESTDIR:-}$prefix"

pc() { # pc FILE UP CFLAGS LIBDIR_REL DESCRIPTION_SUFFIX
  local file=$1 up=$2 cflags=$3 libdir=$4 what=$5
  cat > "$file" <<PC
prefix=\${pcfiledir}/$up
includedir=\${prefix}/include
libdir=\${prefix}/$libdir

Name: pdecore
Description: WoundScan's PDE geometry core (freestanding C11, no heap)$what
Version: 1
Cflags: -I\${includedir}$cflags
Libs: -L\${libdir} -lpdecore
PC
}

install -d "$root/include/pdecore" "$root/lib/pkgconfig" "$root/bin" "$root/share/man/man1"
install -m 644 pdecore/include/pdecore/*.h "$root/include/pdecore/"
install -m 644 "$b/host-double/libpdecore.a" "$root/lib/libpdecore.a"
pc "$root/lib/pkgconfig/pdecore.pc" "../.." "" "lib" ", host, pde_real = double"
for spec in "$@"; do
  t=${spec%%:*}
  flags=${spec#*:}
  lib="$b/cross/$t/libpdecore.a"
  [ -f "$lib" ] || lib="$b/$t/libpdecore.a"
  [ -f "$lib" ] || continue
  install -d "$root/lib/$t/pkgconfig"
  install -m 644 "$lib" "$root/lib/$t/libpdecore.a"
  pc "$root/lib/$t/pkgconfig/pdecore.pc" "../../.." "${flags:+ $flags}" "lib/$t" ", $t"
done
if [ -f "$b/lib/libwoundscan-libcamera.so" ]; then
  install -m 755 "$b/lib/libwoundscan-libcamera.so" "$root/lib/libwoundscan-libcamera.so"
fi
for p in "${progs[@]}"; do
  n=$(basename "$p")
  install -m 755 "$p" "$root/bin/$n"
  [ -f "$b/man/$n.1" ] && install -m 644 "$b/man/$n.1" "$root/share/man/man1/$n.1"
done
echo "installed into $root"
