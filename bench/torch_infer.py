#!/usr/bin/env python3
"""PyTorch eager peer of `uavsafe bench infer`: the cross-fusion SqueezeNet 1.1 of
bench/torch_train.py plus the presence head (same shape as the box head, 2 outputs, softmax),
timed at inference (torch.inference_mode) on one random input.

Prints one JSON line: engine, height, width, batch, threads, iters, ms_mean, ms_median, ms_min.

Usage: bench/torch_infer.py [--height 260] [--width 346] [--iters 50] [--warmup 5] [--threads 2]
"""
import argparse
import json
import os
import statistics
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_train import CrossFusion, out_len  # noqa: E402


class TwoHeads(CrossFusion):
    def __init__(self, height, width, reduce=16, hidden=128):
        super().__init__(height, width, reduce, hidden)
        ch = self.reduce.in_channels
        self.p_reduce = nn.Conv2d(ch, reduce, 1)
        self.p_fc1 = nn.Linear(reduce * out_len(height) * out_len(width), hidden)
        self.p_fc2 = nn.Linear(hidden, 2)

    def forward(self, x):
        y = self.features(x)
        b = F.relu(self.reduce(y)).flatten(1)
        p = F.relu(self.p_reduce(y)).flatten(1)
        box = torch.sigmoid(self.fc2(F.relu(self.fc1(b))))
        presence = torch.softmax(self.p_fc2(F.relu(self.p_fc1(p))), 1)
        return box, presence


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--height", type=int, default=260)
    ap.add_argument("--width", type=int, default=346)
    ap.add_argument("--iters", type=int, default=50)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    model = TwoHeads(a.height, a.width).eval()
    x = torch.rand(1, 6, a.height, a.width)
    ms = []
    with torch.inference_mode():
        for i in range(a.warmup + a.iters):
            t0 = time.perf_counter()
            model(x)
            if i >= a.warmup:
                ms.append((time.perf_counter() - t0) * 1e3)
    print(json.dumps({"engine": "pytorch-eager", "height": a.height, "width": a.width, "batch": 1,
                      "threads": a.threads, "iters": a.iters, "ms_mean": statistics.fmean(ms),
                      "ms_median": statistics.median(ms), "ms_min": min(ms)}))


if __name__ == "__main__":
    main()
