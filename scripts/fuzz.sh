#!/usr/bin/env bash
# Runs each libFuzzer target for S seconds over its seeds (DIR/seeds/<target>, made from
# code) and its growing corpus (DIR/corpus/<target>), and prints per target
#   fuzz TARGET: E execs, C crashes
#   fuzz TARGET: coverage N edges, F features, corpus K inputs
# A crash, leak, timeout (20 s an input) or out-of-memory (2.5 GiB) stops that target,
# leaves its input in DIR/artifacts/ and makes the script exit 1.
#   fuzz.sh S DIR TARGET...
set -u
secs="$1"; dir="$2"; shift 2
mkdir -p "$dir/artifacts"
rc=0
for t in "$@"; do
  seeds="$dir/seeds/${t%-float}"
  corpus="$dir/corpus/$t"
  log="$dir/$t.log"
  mkdir -p "$corpus"
  before=$(ls "$dir/artifacts" | grep -c "^$t-" || true)
  FUZZ_CAPTURE="$dir/capture" ASAN_OPTIONS=detect_leaks=1 \
    "$dir/fuzz_$t" -max_total_time="$secs" -timeout=20 -rss_limit_mb=2560 -print_final_stats=1 \
      -artifact_prefix="$dir/artifacts/$t-" "$corpus" "$seeds" >"$log" 2>&1 </dev/null
  status=$?
  after=$(ls "$dir/artifacts" | grep -c "^$t-" || true)
  crashes=$((after - before))
  if [ "$status" -ne 0 ] && [ "$crashes" -eq 0 ]; then
    crashes=1
  fi
  execs=$(awk '/stat::number_of_executed_units/ {print $2}' "$log" | tail -1)
  cov=$(grep -aoE 'cov: [0-9]+ ft: [0-9]+ corp: [0-9]+' "$log" | tail -1)
  echo "fuzz $t: ${execs:-0} execs, $crashes crashes"
  if [ -n "$cov" ]; then
    set -- $cov "$@"
    echo "fuzz $t: coverage $2 edges, $4 features, corpus $6 inputs"
    shift 6
  fi
  if [ "$crashes" -ne 0 ]; then
    grep -aE 'ERROR|SUMMARY|fuzz check failed|Test unit written|==[0-9]+==' "$log" | head -20
    echo "!! fuzz $t: see $log"
    rc=1
  fi
done
exit $rc
