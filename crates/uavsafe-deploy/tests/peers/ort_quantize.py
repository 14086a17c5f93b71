"""Peer for tests/int8.rs: onnxruntime's own static QDQ quantiser on the same calibration frames.

Usage: ort_quantize.py FLOAT.onnx CALIB.f32 N_CALIB TEST.f32 N_TEST H W OUT_PREFIX
Writes OUT_PREFIX.onnx (onnxruntime's int8 model), OUT_PREFIX.box / .presence (its outputs on the
test frames, float32) and prints JSON {name: [scales...]} of every *_scale initializer.
"""
import json
import sys

import numpy as np
import onnx
import onnxruntime as ort
from onnx import numpy_helper
from onnxruntime.quantization import (CalibrationDataReader, CalibrationMethod, QuantFormat,
                                      QuantType, quantize_static)

fp, calib, nc, test, nt, h, w, out = sys.argv[1:9]
nc, nt, h, w = int(nc), int(nt), int(h), int(w)
frames = np.fromfile(calib, dtype="<f4").reshape(nc, 1, 6, h, w)


class Reader(CalibrationDataReader):
    def __init__(self):
        self.it = iter(frames)

    def get_next(self):
        x = next(self.it, None)
        return None if x is None else {"input": x}


quantize_static(fp, out + ".onnx", Reader(), quant_format=QuantFormat.QDQ, per_channel=True,
                activation_type=QuantType.QInt8, weight_type=QuantType.QInt8,
                calibrate_method=CalibrationMethod.MinMax)
m = onnx.load(out + ".onnx")
scales = {t.name[: -len("_scale")]: numpy_helper.to_array(t).reshape(-1).astype(float).tolist()
          for t in m.graph.initializer if t.name.endswith("_scale")}
x = np.fromfile(test, dtype="<f4").reshape(nt, 6, h, w)
s = ort.InferenceSession(out + ".onnx", providers=["CPUExecutionProvider"])
boxes, pres = [], []
for i in range(nt):  # one by one: the float file may have a fixed batch of 1
    b, p = s.run(["box", "presence"], {"input": x[i:i + 1]})
    boxes.append(b)
    pres.append(p)
np.concatenate(boxes).astype("<f4").tofile(out + ".box")
np.concatenate(pres).astype("<f4").tofile(out + ".presence")
print(json.dumps(scales))
