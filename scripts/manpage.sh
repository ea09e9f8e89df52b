#!/usr/bin/env bash
# Writes a man page (roff, section 1) for a program from its own --help output, to stdout:
#   scripts/manpage.sh PROGRAM "ONE-LINE DESCRIPTION" [COMMAND...]
# Each COMMAND's `PROGRAM COMMAND --help` becomes a subsection of COMMANDS. Fails (and
# writes nothing useful) when a --help exits non-zero or prints nothing, so a page never
# documents a program that does not run.
set -euo pipefail
prog=$1
desc=$2
shift 2
name=$(basename "$prog")

# roff-safe verbatim text: backslashes doubled, a leading . or ' protected
verbatim() {
  sed -e 's/\\/\\e/g' -e "s/^\\([.']\\)/\\\\\\&\\1/"
}

help_of() {
  local out
  if ! out=$("$prog" "$@" --help 2>&1); then
    echo "manpage: '$name $* --help' failed" >&2
    exit 1
  fi
  if [ -z "$out" ]; then
    echo "manpage: '$name $* --help' printed nothing" >&2
    exit 1
  fi
  printf '%s\n' "$out"
}

main_help=$(help_of)
upper=$(printf '%s' "$name" | tr '[:lower:]' '[:upper:]')
printf '.TH %s 1 "" "WoundScan" "User Commands"\n' "$upper"
printf '.SH NAME\n%s \\- %s\n' "$name" "$desc"
printf '.SH SYNOPSIS\n.nf\n'
printf '%s\n' "$main_help" | verbatim
printf '.fi\n'
if [ $# -gt 0 ]; then
  printf '.SH COMMANDS\n'
  for cmd in "$@"; do
    sub=$(help_of "$cmd")
    printf '.SS %s\n.nf\n' "$cmd"
    printf '%s\n' "$sub" | verbatim
    printf '.fi\n'
  done
fi
printf '.SH EXIT STATUS\n0 success; 1 failure, with one line on standard error saying why; 2 usage error.\n'
printf '.SH SEE ALSO\nThe WoundScan documentation: docs/design.md, docs/measurements.md, docs/capture-format.md in the source tree.\n'
