"""Peer for benches/radar_frame.rs: times numpy's range-Doppler step on the same cube.

usage: numpy_rd.py CUBE.npy  (complex64, chirps x antennas x samples)
Prints one line: `seconds_per_frame <float>` (best of 5 runs of timeit, by thread CPU time, as the
Rust side measures) for: Hann window, FFT
along samples, Hann window, FFT along chirps, power summed over antennas.
"""
import sys
import time
import timeit

import numpy as np


def main():
    cube = np.load(sys.argv[1])
    nc, na, ns = cube.shape
    wr = np.hanning(ns).astype(np.float32)
    wd = np.hanning(nc).astype(np.float32)[:, None, None]

    def step():
        x = np.fft.fft(cube * wr, axis=2)
        x = np.fft.fft(x * wd, axis=0)
        return np.fft.fftshift((np.abs(x) ** 2).sum(axis=1), axes=0)

    n = 200
    best = min(timeit.repeat(step, number=n, repeat=5, timer=time.thread_time)) / n
    print(f"seconds_per_frame {best:.9f}")


if __name__ == '__main__':
    main()
