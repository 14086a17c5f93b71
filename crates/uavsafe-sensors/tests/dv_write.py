"""Writes small AEDAT 4.0 files with iniVation's dv-processing, for the tests to read back:
dv_write.py OUTDIR writes OUTDIR/<C>.aedat4 for each compression C in NONE, LZ4, LZ4_HIGH, ZSTD,
ZSTD_HIGH. Contents: 1000 events
(t = 1000 + i, x = i % 346, y = i % 260, on = i % 3 == 0), one BGR frame (pixel value (x + y + c) % 256)
at t = 5000 with 300 us exposure, IMU samples k = 0..4 (t = 6000 + k, accelerometerZ = -1 - k/8),
triggers APS_FRAME_START at 7000 and APS_FRAME_END at 7001."""
import sys

import numpy as np
import dv_processing as dv

def write(out, comp):
    cfg = dv.io.MonoCameraWriter.Config("DAVIS346_dv")
    cfg.addEventStream((346, 260))
    cfg.addFrameStream((346, 260))
    cfg.addImuStream()
    cfg.addTriggerStream()
    cfg.compression = getattr(dv.CompressionType, comp)
    w = dv.io.MonoCameraWriter(out, cfg)
    st = dv.EventStore()
    for i in range(1000):
        st.push_back(1000 + i, i % 346, i % 260, i % 3 == 0)
    w.writeEvents(st)
    yy, xx, cc = np.meshgrid(np.arange(260), np.arange(346), np.arange(3), indexing="ij")
    img = ((xx + yy + cc) % 256).astype(np.uint8)
    f = dv.Frame(5000, 300, 0, 0, img, dv.FrameSource.SENSOR)
    w.writeFrame(f)
    for k in range(5):
        w.writeImu(dv.IMU(6000 + k, 25.0, 0.0, 0.0, -1.0 - k / 8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    w.writeTrigger(dv.Trigger(7000, dv.TriggerType.APS_FRAME_START))
    w.writeTrigger(dv.Trigger(7001, dv.TriggerType.APS_FRAME_END))
    del w


for comp in ["NONE", "LZ4", "LZ4_HIGH", "ZSTD", "ZSTD_HIGH"]:
    write(f"{sys.argv[1]}/{comp}.aedat4", comp)
