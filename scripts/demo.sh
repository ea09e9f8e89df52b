#!/usr/bin/env bash
# make demo: a simulated venous leg ulcer, measured through the HAL as the device would
# measure it. The simulator renders each pattern's frame when the projector shows it;
# the streaming decoder takes the frame and hands it back; nothing is read from disk.
# A recorded copy of the same shot is written too, for looking at and replaying. Then a
# short healing series is recorded visit by visit in a record store and its history printed.
set -euo pipefail
out=build/demo
scene=limb-ulcer
mkdir -p "$out"
echo "== rendering a recorded copy of the shot (host-sim): $out/capture"
build/bin/woundsim render --scene "$scene" --seed 1 --out "$out/capture"
build/bin/woundsim sheet "$out/capture" --png "$out/capture-sheet.png"
echo
echo "== measuring through the simulated HAL: woundscan measure sim:$scene,seed=1"
build/bin/woundscan measure "sim:$scene,seed=1" --report-dir "$out" \
  --png "$out/overlay.png" --ply "$out/wound.ply" --time
echo
echo "== the same shot replayed from its recording: woundscan measure $out/capture"
build/bin/woundscan measure "$out/capture" --json > "$out/report-replayed.json"
python3 - "$out/report.json" "$out/report-replayed.json" "$out/capture/capture.json" <<'PY' 2>/dev/null || true
import json, sys
live, rec, cap = (json.load(open(p)) for p in sys.argv[1:4])
t = cap["truth"]["metrics"]
print("%-14s %10s %10s %10s" % ("", "through HAL", "replayed", "truth"))
for k in ("area_mm2", "volume_mm3", "max_depth_mm", "perimeter_mm", "length_mm", "width_mm"):
    print("%-14s %10.2f %10.2f %10.2f" % (k, live["metrics"][k], rec["metrics"][k], t[k]))
PY
echo
echo "== a nurse's round: 5 weekly visits of a healing limb ulcer (host-sim series, k = 0.03/day)"
build/bin/woundsim series --scene limb-ulcer --visits 5 --interval-days 7 --k 0.03 --seed 1 \
  --out "$out/series" --quiet
rm -f "$out/records.db" "$out/records.db-wal" "$out/records.db-shm"
for v in "$out"/series/visit_0*; do
  build/bin/woundscan visit "$v" --db "$out/records.db" --patient demo-01 --wound W1 \
    --aetiology venous --site "left medial malleolus" | grep -E "^  (stored|trend|REVIEW) |^ {16}healing" || true
done
echo
echo "== woundscan history --db $out/records.db --patient demo-01 --forecast 2026-02-09 (a week after the last visit)"
build/bin/woundscan history --db "$out/records.db" --patient demo-01 --png "$out/history.png" \
  --forecast 2026-02-09
build/bin/woundscan export --db "$out/records.db" --patient demo-01 --fhir "$out/fhir-bundle.json"
echo
echo "wrote $out/report.txt, $out/report.json, $out/overlay.png, $out/wound.ply, $out/capture/,"
echo "      $out/series/, $out/records.db, $out/history.png, $out/fhir-bundle.json"
