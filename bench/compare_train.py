#!/usr/bin/env python3
"""Runs `uavsafe bench train --json` and bench/torch_train.py with the same settings (batch, height,
width, steps, threads) back to back, repeats each pair, and prints every JSON line, then per batch size
the median samples/s of both, the ratio burn/PyTorch and the peak resident memory of each run.

Peak memory is the child's ru_maxrss from wait4 (the whole process: libraries, weights, activations,
gradients, optimizer state), so both peers are measured the same way.

Usage (from the repository root, with the PyTorch venv's python):
  $HOME/.cache/uavsafe/torch-venv/bin/python bench/compare_train.py \
      [--uavsafe target/release/uavsafe] [--batch 1 8 16 32] [--height 260] [--width 346] \
      [--steps 5] [--threads 2] [--repeat 3] [--backend flex]

The burn binary must be built first (`cargo build --release -p uavsafe-cli`). burn's thread count is
set through RAYON_NUM_THREADS, PyTorch's through torch.set_num_threads.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def run_child(cmd, env):
    """Runs cmd; returns (last JSON line of stdout as dict, peak RSS in MiB). Raises on failure."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        p = subprocess.Popen(cmd, stdout=out, stderr=err, env=env)
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read().decode(), err.read().decode()
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited with {p.returncode}:\n{stderr[-2000:]}")
    lines = [l for l in stdout.splitlines() if l.startswith("{")]
    if not lines:
        raise RuntimeError(f"{' '.join(cmd)} printed no JSON line:\n{stdout[-2000:]}")
    result = json.loads(lines[-1])
    # Linux reports ru_maxrss in KiB.
    result["peak_rss_mb"] = round(usage.ru_maxrss / 1024, 1)
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--uavsafe", default=None,
                    help="uavsafe binary (default: $CARGO_TARGET_DIR or target, release/uavsafe)")
    ap.add_argument("--torch-python", default=sys.executable, help="python with torch")
    ap.add_argument("--batch", type=int, nargs="+", default=[16])
    ap.add_argument("--height", type=int, default=260)
    ap.add_argument("--width", type=int, default=346)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--backend", default="flex", help="burn backend (flex, wgpu, cuda, tch)")
    a = ap.parse_args()
    exe = a.uavsafe or os.path.join(os.environ.get("CARGO_TARGET_DIR", "target"), "release", "uavsafe")
    if not os.path.exists(exe):
        sys.exit(f"{exe} not found: build it with `cargo build --release -p uavsafe-cli` or pass --uavsafe")
    env = dict(os.environ, RAYON_NUM_THREADS=str(a.threads), OMP_NUM_THREADS=str(a.threads))
    summary = []
    for batch in a.batch:
        common = ["--batch", str(batch), "--height", str(a.height), "--width", str(a.width),
                  "--steps", str(a.steps)]
        burn_cmd = [exe, "bench", "train", "--json", "--backend", a.backend] + common
        torch_cmd = [a.torch_python, os.path.join(HERE, "torch_train.py"), "--threads",
                     str(a.threads)] + common
        runs = {"burn": [], "torch": []}
        for _ in range(a.repeat):
            for name, cmd in (("burn", burn_cmd), ("torch", torch_cmd)):
                r = run_child(cmd, env)
                print(json.dumps(r), flush=True)
                runs[name].append(r)
        med = {k: statistics.median(r["samples_per_s"] for r in v) for k, v in runs.items()}
        rss = {k: max(r["peak_rss_mb"] for r in v) for k, v in runs.items()}
        summary.append({
            "batch": batch, "height": a.height, "width": a.width, "threads": a.threads,
            "repeat": a.repeat,
            "burn_backend": runs["burn"][0]["backend"], "burn_samples_per_s": round(med["burn"], 3),
            "torch_backend": runs["torch"][0]["backend"], "torch_samples_per_s": round(med["torch"], 3),
            "ratio_burn_over_torch": round(med["burn"] / med["torch"], 3),
            "burn_peak_rss_mb": rss["burn"], "torch_peak_rss_mb": rss["torch"],
        })
    print("# medians over --repeat runs; peak RSS is the largest of the runs")
    for s in summary:
        print(json.dumps(s))
    print(f"{'batch':>5} {'burn s/s':>9} {'torch s/s':>9} {'ratio':>6} {'burn MiB':>9} {'torch MiB':>9}")
    for s in summary:
        print(f"{s['batch']:>5} {s['burn_samples_per_s']:>9.2f} {s['torch_samples_per_s']:>9.2f} "
              f"{s['ratio_burn_over_torch']:>6.2f} {s['burn_peak_rss_mb']:>9.0f} {s['torch_peak_rss_mb']:>9.0f}")


if __name__ == "__main__":
    main()
