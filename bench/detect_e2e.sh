#!/usr/bin/env bash
# End-to-end `uavsafe detect` at 6x260x346: simulate a 2 s recording, train 1 + 1 epochs at full
# resolution, export to ONNX, replay it >= 10 000 frames through onnxruntime (and once through tract).
# Usage: UAVSAFE=path/to/uavsafe OUT=/tmp/live_bench UAVSAFE_PYTHON=.../venv/bin/python bash bench/detect_e2e.sh
set -euo pipefail
B="${UAVSAFE:-target/release/uavsafe}"
D="${OUT:-/tmp/live_bench}"
export UAVSAFE_PYTHON="${UAVSAFE_PYTHON:-$HOME/.cache/uavsafe/venv/bin/python}"
mkdir -p "$D"
[ -d "$D/data/f-aisles-1" ] || "$B" simulate --out "$D/data" --only f-aisles-1 --duration 2 --seed 1
# The radar -> image homography from the simulated reflector recording, beside the recording, so
# that detect draws the radar columns as training did.
[ -f "$D/data/calibration.toml" ] || "$B" calibrate --recording "$D/data/calibration" --out "$D/data/calibration.toml"
cat > "$D/full.toml" <<'T'
epochs_box = 1
epochs_presence = 1
batch_size = 16
[model]
height = 260
width = 346
T
[ -d "$D/run/model" ] || "$B" train --config "$D/full.toml" --data "$D/data" --out "$D/run"
[ -f "$D/m.onnx" ] || "$B" export --model "$D/run" --out "$D/m.onnx"
echo "== onnxruntime"
"$B" detect --recording "$D/data/f-aisles-1" --model "$D/m.onnx" --engine onnxruntime --loop "${LOOPS:-167}" --json-out "$D/ort.jsonl" | tail -1
echo "== tract"
"$B" detect --recording "$D/data/f-aisles-1" --model "$D/m.onnx" --engine tract --loop "${TLOOPS:-1}" --json-out "$D/tract.jsonl" | tail -1
