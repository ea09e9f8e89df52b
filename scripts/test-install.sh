#!/usr/bin/env bash
# The installed tree works on its own: `make install` into a temporary DESTDIR, then a
# program from outside the source tree (tests/install/pdecore_client.c, copied away) is
# built with `pkg-config --cflags --libs pdecore` alone (PKG_CONFIG_PATH into the staged
# tree) and run; the same for aarch64 Linux under qemu-aarch64 when that build was
# installed. Also checks the programs and man pages are there and the pages render.
#   scripts/test-install.sh MAKE
set -euo pipefail
make_cmd=${1:-make}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/woundscan-install.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fail() { echo "install: FAIL: $*" >&2; exit 1; }

$make_cmd -s --no-print-directory install PREFIX=/usr DESTDIR="$tmp/stage" >"$tmp/log" 2>&1 ||
  { cat "$tmp/log" >&2; fail "make install"; }
root="$tmp/stage/usr"
for f in lib/libpdecore.a lib/pkgconfig/pdecore.pc include/pdecore/pde.h include/pdecore/grid.h \
         bin/woundscan bin/woundsim share/man/man1/woundscan.1 share/man/man1/woundsim.1; do
  [ -s "$root/$f" ] || fail "$f was not installed"
done
for m in woundscan woundsim; do
  grep -q "^\.TH ${m^^} 1" "$root/share/man/man1/$m.1" || fail "$m.1 is not a man page"
  grep -q "usage: $m" "$root/share/man/man1/$m.1" || fail "$m.1 does not hold $m's --help"
  if command -v groff >/dev/null; then
    groff -man -Tutf8 -ww -z "$root/share/man/man1/$m.1" 2>"$tmp/groff" || fail "$m.1 does not render"
    [ ! -s "$tmp/groff" ] || { cat "$tmp/groff" >&2; fail "$m.1 has roff warnings"; }
  fi
done
"$root/bin/woundscan" --help >/dev/null || fail "the installed woundscan does not run"

# a client outside the tree: nothing but pkg-config's flags
mkdir "$tmp/client"
cp tests/install/pdecore_client.c "$tmp/client/"
cd "$tmp/client"
flags=$(PKG_CONFIG_PATH="$root/lib/pkgconfig" pkg-config --cflags --libs pdecore) ||
  fail "pkg-config does not find pdecore in the staged tree"
case "$flags" in *"$root"*) ;; *) fail "pkg-config's flags do not point into the staged tree: $flags" ;; esac
cc -std=c11 -Wall -Werror -o client pdecore_client.c $flags || fail "the client does not build with: $flags"
./client || fail "the client built against the installed host library failed"
n=1
t=aarch64-linux
if [ -f "$root/lib/$t/pkgconfig/pdecore.pc" ] && command -v aarch64-linux-gnu-gcc >/dev/null &&
   command -v qemu-aarch64 >/dev/null; then
  flags=$(PKG_CONFIG_PATH="$root/lib/$t/pkgconfig" pkg-config --cflags --libs pdecore)
  case "$flags" in *-DPDE_REAL_FLOAT*) ;; *) fail "$t's pdecore.pc lacks -DPDE_REAL_FLOAT: $flags" ;; esac
  aarch64-linux-gnu-gcc -std=c11 -Wall -Werror -o client-$t pdecore_client.c $flags ||
    fail "the client does not build for $t with: $flags"
  qemu-aarch64 -L /usr/aarch64-linux-gnu ./client-$t || fail "the $t client failed under qemu-aarch64"
  n=2
fi
echo "install: $n client program(s) built with pkg-config alone against the staged tree and run"
