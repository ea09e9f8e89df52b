#!/usr/bin/env bash
# Runs test programs (cmocka, or tests/target/minitest on emulated targets), reads
# their "[  PASSED  ] N test(s)." / "[  FAILED  ] N test(s)" lines and prints one
# closing "LABEL: N passed, N failed" line. A program that crashes or exits non-zero
# without a summary counts as one failed test. Exit status 1 if anything failed.
#   run-tests.sh [--wrap CMD] [--machine M] [--show REGEX] LABEL PROG...
# --show prints each program's output lines that match REGEX (a result line).
# With TEST_TALLY=FILE, appends "passed failed" to FILE (for .ci/run's total).
# TEST_TIMEOUT=S: seconds a program may take (default 600).
set -u
wrap=""
machine=""
show=""
while [ $# -gt 0 ]; do
  case "$1" in
    --wrap) wrap="$2"; shift 2 ;;
    --machine) machine="$2"; shift 2 ;;
    --show) show="$2"; shift 2 ;;
    *) break ;;
  esac
done
label="$1"; shift
passed=0; failed=0
for prog in "$@"; do
  if [ -n "$machine" ]; then
    cmd=(${wrap%% -kernel} -M "$machine" -kernel "$prog")
  elif [ -n "$wrap" ]; then
    cmd=($wrap "$prog")
  else
    cmd=("$prog")
  fi
  out=$(timeout "${TEST_TIMEOUT:-600}" "${cmd[@]}" 2>&1 </dev/null)
  rc=$?
  [ -n "$show" ] && grep -aE "$show" <<<"$out"
  p=$(grep -aoE '^\[  PASSED  \] [0-9]+ test' <<<"$out" | grep -oE '[0-9]+' | awk '{s+=$1} END {print s+0}')
  f=$(grep -aoE '^\[  FAILED  \] [0-9]+ test' <<<"$out" | grep -oE '[0-9]+' | awk '{s+=$1} END {print s+0}')
  if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
    f=1
    echo "$out" | tail -20
    echo "!! $prog exited with status $rc"
  elif [ "$f" -ne 0 ]; then
    grep -aE '^\[  (FAILED|ERROR) |^\[   LINE   \]' <<<"$out"
  fi
  [ "$f" -ne 0 ] && echo "FAILED: $label $(basename "$prog"): $f failed"
  printf "  %-10s %-44s %4d passed %3d failed\n" "$label" "${prog#build/}" "$p" "$f"
  passed=$((passed + p)); failed=$((failed + f))
done
echo "$label: $passed passed, $failed failed"
[ -n "${TEST_TALLY:-}" ] && echo "$passed $failed" >> "$TEST_TALLY"
[ "$failed" -eq 0 ]
