#!/usr/bin/env python3
"""PyTorch peer of `uavsafe_nn::bench_train`: the same cross-fusion SqueezeNet 1.1 (highway on
channels 3-5, box head 1x1 conv -> Linear -> ReLU -> Linear(4) -> sigmoid), berHu loss with the
batch-max c, Adam(lr 5e-5, eps 1e-8), timed phase-1 training steps on random inputs.

Prints one JSON line with the keys of BenchResult: backend, batch, height, width, steps, samples_per_s,
peak_rss_mb (peak resident memory of the process).

Usage: bench/torch_train.py [--batch 16] [--height 260] [--width 346] [--steps 5] [--threads 2]
Needs torch (e.g. the venv that scripts/make_squeezenet_fixture.py makes).
"""
import argparse
import json
import resource
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


class Fire(nn.Module):
    def __init__(self, inplanes, squeeze, e1, e3):
        super().__init__()
        self.squeeze = nn.Conv2d(inplanes, squeeze, 1)
        self.expand1x1 = nn.Conv2d(squeeze, e1, 1)
        self.expand3x3 = nn.Conv2d(squeeze, e3, 3, padding=1)

    def forward(self, x):
        s = F.relu(self.squeeze(x))
        return torch.cat([F.relu(self.expand1x1(s)), F.relu(self.expand3x3(s))], 1)


STAGES = [[(16, 64, 64), (16, 64, 64)], [(32, 128, 128), (32, 128, 128)],
          [(48, 192, 192), (48, 192, 192), (64, 256, 256), (64, 256, 256)]]


def out_len(length, stem_k=3):
    length = (length - stem_k) // 2 + 1
    for _ in range(3):
        length = -(-(length - 3) // 2) + 1
    return length


class CrossFusion(nn.Module):
    def __init__(self, height, width, reduce=16, hidden=128):
        super().__init__()
        self.conv1 = nn.Conv2d(6, 64, 3, stride=2)
        fires, ch = [], 64
        self.stage_lens = []
        for stage in STAGES:
            self.stage_lens.append(len(stage))
            for j, (s, e1, e3) in enumerate(stage):
                fires.append(Fire(ch + (3 if j == 0 else 0), s, e1, e3))
                ch = e1 + e3
        self.fires = nn.ModuleList(fires)
        self.reduce = nn.Conv2d(ch + 3, reduce, 1)
        self.fc1 = nn.Linear(reduce * out_len(height) * out_len(width), hidden)
        self.fc2 = nn.Linear(hidden, 4)

    def features(self, x):
        """The backbone with the highway taps: the map both heads read."""
        pool = lambda t: F.max_pool2d(t, 3, 2, ceil_mode=True)
        h = pool(F.max_pool2d(x[:, 3:6], 3, 2))
        taps = [h, pool(h), pool(pool(h))]
        y = F.relu(self.conv1(x))
        k = 0
        for level, n in enumerate(self.stage_lens):
            y = torch.cat([pool(y), taps[level]], 1)
            for _ in range(n):
                y = self.fires[k](y)
                k += 1
        return torch.cat([y, taps[2]], 1)

    def forward(self, x):
        y = F.relu(self.reduce(self.features(x))).flatten(1)
        return torch.sigmoid(self.fc2(F.relu(self.fc1(y))))


def berhu(pred, target):
    e = (pred - target).abs()
    c = (0.2 * e.max()).detach().clamp_min(torch.finfo(torch.float32).tiny)
    return torch.where(e <= c, e, (e * e + c * c) / (2 * c)).mean()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--height", type=int, default=260)
    ap.add_argument("--width", type=int, default=346)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    model = CrossFusion(a.height, a.width)
    opt = torch.optim.Adam(model.parameters(), lr=5e-5, eps=1e-8)
    x = torch.rand(a.batch, 6, a.height, a.width)
    t = torch.rand(a.batch, 4)
    timed = 0.0
    for step in range(a.steps + 1):
        t0 = time.perf_counter()
        opt.zero_grad()
        loss = berhu(model(x), t)
        loss.backward()
        opt.step()
        loss.item()
        if step > 0:
            timed += time.perf_counter() - t0
    print(json.dumps({"backend": f"torch-cpu-{a.threads}threads", "batch": a.batch, "height": a.height,
                      "width": a.width, "steps": a.steps, "samples_per_s": a.batch * a.steps / timed,
                      # Linux reports ru_maxrss in KiB.
                      "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}))


if __name__ == "__main__":
    main()
