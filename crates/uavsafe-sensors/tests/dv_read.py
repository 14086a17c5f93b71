"""Independent AEDAT 4.0 reader for the tests: reads a file with iniVation's dv-processing and
prints per-stream counts and checksums as JSON (one object on stdout)."""
import json
import sys

import dv_processing as dv


def main(path):
    rec = dv.io.MonoCameraRecording(path)
    out = {"camera": rec.getCameraName()}
    if rec.isEventStreamAvailable():
        n = on = st = sx = sy = 0
        w = 0
        while True:
            b = rec.getNextEventBatch()
            if b is None:
                break
            a = b.numpy()
            n += len(a)
            on += int(a["polarity"].sum())
            st += int(a["timestamp"].astype("int64").sum())
            sx += int(a["x"].astype("int64").sum())
            sy += int(a["y"].astype("int64").sum())
            # position-weighted checksum: order matters
            idx = __import__("numpy").arange(w, w + len(a), dtype="int64")
            out.setdefault("wsum", 0)
            out["wsum"] += int(((a["x"].astype("int64") * 1000 + a["y"].astype("int64")) * (idx % 9973)).sum())
            w += len(a)
        out["events"] = {"n": n, "on": on, "sum_t": st % (1 << 61), "sum_x": sx, "sum_y": sy,
                         "resolution": list(rec.getEventResolution())}
    if rec.isFrameStreamAvailable():
        frames = []
        while True:
            f = rec.getNextFrame()
            if f is None:
                break
            img = f.image
            frames.append({"t": int(f.timestamp), "exposure_us": int(f.exposure.total_seconds() * 1e6 + 0.5), "shape": list(img.shape),
                           "sum": int(img.astype("int64").sum()),
                           "first": [int(v) for v in img.reshape(-1)[:4]]})
        out["frames"] = frames
    if rec.isImuStreamAvailable():
        n = st = 0
        sa = 0.0
        while True:
            b = rec.getNextImuBatch()
            if b is None:
                break
            for s in b:
                n += 1
                st += int(s.timestamp)
                sa += float(s.accelerometerX) + 2 * float(s.gyroscopeY) + 3 * float(s.magnetometerZ) + 4 * float(s.temperature)
        out["imu"] = {"n": n, "sum_t": st, "sum_vals": sa}
    if rec.isTriggerStreamAvailable():
        n = st = sty = 0
        while True:
            b = rec.getNextTriggerBatch()
            if b is None:
                break
            for t in b:
                n += 1
                st += int(t.timestamp)
                sty += int(t.type)
        out["triggers"] = {"n": n, "sum_t": st, "sum_type": sty}
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
