"""Python peers of `uavsafe bench all`: each times one step the way a user of that library would
run it, on the input the Rust side wrote, and prints one JSON line {"rate": R} in the unit the
Rust side names (events/s, frames/s).

usage: peers.py KIND INPUT SECONDS
  aedat-dv      AEDAT4 file: dv-processing reads every event batch and every frame
  aedat-pypi    AEDAT4 file: PyPI `aedat` decodes every packet
  tonic         events.bin (i64 t, i16 x, i16 y, u8 p): tonic's ToFrame, one bin, both polarities
  numpy-rd      cube.npy (complex64 chirps x antennas x samples): Hann, FFT in range and Doppler,
                power summed over antennas
  openradar-rd  the same cube through OpenRadar's range_processing + doppler_processing (Hann)

The first call is a warm-up; the timed calls run for at least SECONDS of wall time.
"""
import json
import sys
import time


def timed(step, seconds):
    """Units per second of `step` (which returns the units it processed)."""
    step()
    n, t0 = 0, time.perf_counter()
    while True:
        n += step()
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n / dt


def aedat_dv(path, seconds):
    import dv_processing as dv

    def step():
        n = 0
        rec = dv.io.MonoCameraRecording(path)
        while rec.isRunning():
            ev = rec.getNextEventBatch()
            if ev is None:
                break
            n += len(ev)
        rec = dv.io.MonoCameraRecording(path)
        while rec.getNextFrame() is not None:
            pass
        return n

    return timed(step, seconds)


def aedat_pypi(path, seconds):
    import aedat

    def step():
        n = 0
        for packet in aedat.Decoder(path):
            if "events" in packet:
                n += len(packet["events"])
        return n

    return timed(step, seconds)


def tonic_frames(path, seconds):
    import numpy as np
    import tonic.transforms as T

    raw = np.fromfile(path, dtype=np.dtype([("t", "<i8"), ("x", "<i2"), ("y", "<i2"), ("p", "u1")]))
    ev = np.zeros(len(raw), dtype=np.dtype([("x", "<i2"), ("y", "<i2"), ("t", "<i8"), ("p", "<i1")]))
    ev["x"], ev["y"], ev["t"], ev["p"] = raw["x"], raw["y"], raw["t"], raw["p"]
    tf = T.ToFrame(sensor_size=(346, 260, 2), n_time_bins=1)

    def step():
        tf(ev)
        return len(ev)

    return timed(step, seconds)


def numpy_rd(path, seconds):
    import numpy as np

    cube = np.load(path)
    nc, _, ns = cube.shape
    wr = np.hanning(ns).astype(np.float32)
    wd = np.hanning(nc).astype(np.float32)[:, None, None]

    def step():
        x = np.fft.fft(cube * wr, axis=2)
        x = np.fft.fft(x * wd, axis=0)
        np.fft.fftshift((np.abs(x) ** 2).sum(axis=1), axes=0)
        return 1

    return timed(step, seconds)


def openradar_rd(path, seconds):
    import numpy as np
    import mmwave.dsp as dsp
    from mmwave.dsp.utils import Window

    cube = np.load(path)

    def step():
        rc = dsp.range_processing(cube, window_type_1d=Window.HANNING)
        dsp.doppler_processing(rc, num_tx_antennas=2, clutter_removal_enabled=False,
                               interleaved=False, window_type_2d=Window.HANNING, accumulate=True)
        return 1

    return timed(step, seconds)


KINDS = {
    "aedat-dv": aedat_dv,
    "aedat-pypi": aedat_pypi,
    "tonic": tonic_frames,
    "numpy-rd": numpy_rd,
    "openradar-rd": openradar_rd,
}


def main():
    kind, path, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
    print(json.dumps({"rate": KINDS[kind](path, seconds)}))


if __name__ == "__main__":
    main()
