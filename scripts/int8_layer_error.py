"""Where an int8 QDQ model loses accuracy: the error of every float tensor of the original graph,
in the int8 models given, against the float model, on the same frames.

Usage: python scripts/int8_layer_error.py FLOAT.onnx FRAMES.npy INT8.onnx [INT8.onnx ...]
  FRAMES.npy: float32 NHWC [N, H, W, 6] (what `uavsafe export --int8 --int8-npy` writes).
Prints one row per tensor of the float graph that every model still has (by name): the max
absolute difference from float, relative to the float tensor's max |value|, per int8 model.
Needs onnx and onnxruntime (the test venv: $HOME/.cache/uavsafe/venv).
"""
import sys

import numpy as np
import onnx
import onnxruntime as ort


def with_all_outputs(path, names):
    m = onnx.load(path)
    have = {o.name for o in m.graph.output}
    for n in names:
        if n not in have:
            m.graph.output.append(onnx.helper.make_empty_tensor_value_info(n))
    return m.SerializeToString()


def run(model_bytes, names, x):
    s = ort.InferenceSession(model_bytes, providers=["CPUExecutionProvider"])
    outs = [o.name for o in s.get_outputs() if o.name in names]
    per = [s.run(outs, {"input": x[i:i + 1]}) for i in range(len(x))]
    return {n: np.concatenate([p[k] for p in per]) for k, n in enumerate(outs)}


def main():
    fp, frames, *qs = sys.argv[1:]
    x = np.load(frames).transpose(0, 3, 1, 2).astype(np.float32)
    fm = onnx.load(fp)
    names = [o for n in fm.graph.node for o in n.output
             if n.op_type not in ("Shape", "Gather", "Concat", "Reshape")
             or o in ("box", "presence")]
    qmodels = [onnx.load(q) for q in qs]
    common = [n for n in names if all(any(n in nd.output for nd in qm.graph.node) for qm in qmodels)]
    ref = run(with_all_outputs(fp, common), set(common), x)
    res = [run(with_all_outputs(q, common), set(common), x) for q in qs]
    print("tensor".ljust(24) + "".join(q.split("/")[-1][:18].rjust(20) for q in qs))
    for n in common:
        if n not in ref or any(n not in r for r in res):
            continue
        scale = float(np.abs(ref[n]).max()) or 1.0
        row = [float(np.abs(r[n] - ref[n]).max()) / scale for r in res]
        print(n[:24].ljust(24) + "".join(f"{v:20.4f}" for v in row))


if __name__ == "__main__":
    main()
