#!/usr/bin/env bash
# make demo: a simulated venous leg ulcer, measured through the HAL as the device would
# measure it. The simulator renders each pattern's frame when the projector shows it;
# the streaming decoder takes the frame and hands it back; nothing is read from disk.
# A recorded copy of the same shot is written too, for looking at and replaying.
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
echo "wrote $out/report.txt, $out/report.json, $out/overlay.png, $out/wound.ply, $out/capture/"
