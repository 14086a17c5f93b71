#!/usr/bin/env bash
# Converts an exported float ONNX file (uavsafe export) into a full-int8 TFLite file for the
# Coral edge-TPU, with onnx2tf in its own venv (TensorFlow does not belong in the test venv).
#
# Usage: scripts/onnx_to_tflite.sh MODEL.onnx OUT_DIR [CALIB.npy]
#   CALIB.npy: calibration frames, float32 NHWC [N, H, W, 6] in [0, 1]
#              (uavsafe export --int8 --int8-data DATA --int8-npy CALIB.npy writes them).
#   Without it onnx2tf writes the float32/float16 .tflite files only.
# The venv is $HOME/.cache/uavsafe/onnx2tf-venv (made on first use; needs PyPI).
# The TFLite input is NHWC [1, H, W, 6] (onnx2tf transposes the NCHW input); the outputs are the
# 2-D box [1, 4] and presence [1, 2], unchanged.
# Then, on a machine with Coral's apt repository: edgetpu_compiler OUT_DIR/*_full_integer_quant.tflite
set -euo pipefail
onnx=${1:?usage: $0 MODEL.onnx OUT_DIR [CALIB.npy]}
out=${2:?usage: $0 MODEL.onnx OUT_DIR [CALIB.npy]}
calib=${3:-}
venv=${ONNX2TF_VENV:-$HOME/.cache/uavsafe/onnx2tf-venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --upgrade pip
  # onnx2tf and the versions it is tested with; ai-edge-litert runs the result (LiteRT).
  "$venv/bin/pip" install --quiet onnx2tf "tensorflow-cpu>=2.17,<2.20" tf_keras onnx \
    onnx_graphsurgeon sng4onnx psutil ai-edge-litert numpy
fi
mkdir -p "$out"
args=(-i "$onnx" -o "$out")
if [ -n "$calib" ]; then
  # Full-int8 (-oiqt) calibrated on our frames; the tensor T is already in [0, 1], so mean 0, std 1.
  args+=(-oiqt -qt per-channel -cind input "$calib" "[[[[0,0,0,0,0,0]]]]" "[[[[1,1,1,1,1,1]]]]")
fi
"$venv/bin/onnx2tf" "${args[@]}"
ls -l "$out"/*.tflite
