"""Peer for tests/openradar_capture.rs: the range-Doppler map OpenRadar (PyPI `openradar`, module
`mmwave.dsp`) computes from the real ADC cube.

usage: openradar_rd_map.py CUBE.npy OUT.bin
Writes, as little-endian float64, two maps of shape (range bins, Doppler bins), Doppler fftshifted
(zero velocity in the middle column): first without windows, then with Hann windows in range and
Doppler. Each is OpenRadar's detection matrix: sum over virtual antennas of log2 |2-D FFT|.
"""
import sys

import numpy as np
import mmwave.dsp as dsp
from mmwave.dsp.utils import Window


def main():
    src, out = sys.argv[1], sys.argv[2]
    raw = np.load(src)
    # Real and imaginary parts each hold an int16 stored unsigned (DESIGN.md section 9).
    re = raw.real.astype(np.int64)
    im = raw.imag.astype(np.int64)
    re = np.where(re >= 32768, re - 65536, re)
    im = np.where(im >= 32768, im - 65536, im)
    cube = (re + 1j * im).astype(np.complex64)  # (chirps, virtual antennas, samples)
    maps = []
    for win in (None, Window.HANNING):
        rc = dsp.range_processing(cube, window_type_1d=win)
        det, _ = dsp.doppler_processing(
            rc, num_tx_antennas=2, clutter_removal_enabled=False, interleaved=False,
            window_type_2d=win, accumulate=True)
        maps.append(np.fft.fftshift(det, axes=1).astype('<f8'))
    with open(out, 'wb') as f:
        for m in maps:
            f.write(np.ascontiguousarray(m).tobytes())
    print(maps[0].shape)


if __name__ == '__main__':
    main()
