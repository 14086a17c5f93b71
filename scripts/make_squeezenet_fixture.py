#!/usr/bin/env python3
"""Make the SqueezeNet peer fixture for crates/uavsafe-nn/tests/squeezenet_peer.rs.

Builds torchvision's squeezenet1_0 and squeezenet1_1 with random weights (torch.manual_seed; no
pretrained download), runs their `features` on one fixed input and writes, per version, into
crates/uavsafe-nn/tests/fixtures/:

  squeezenet1_X_features.safetensors   weights under torchvision's names (features.N.*), f32
  squeezenet1_X_io.safetensors         "input" [1,3,64,80] and "expected" (= features(input)), f32

The Rust test reads only these files; it never needs torch.

Usage: scripts/make_squeezenet_fixture.py [--venv DIR]
  Creates DIR (default ~/.cache/uavsafe/torch-venv) with torch + torchvision + safetensors from
  PyPI if it is missing, then re-runs itself inside it. torch runs on the CPU here.
"""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "crates" / "uavsafe-nn" / "tests" / "fixtures"
HEIGHT, WIDTH = 64, 80
SEED = 20240611


def ensure_venv(venv: Path) -> None:
    py = venv / "bin" / "python"
    if not py.exists():
        subprocess.check_call([sys.executable, "-m", "venv", str(venv)])
        # PyTorch from PyPI only imports together with its CUDA packages (large download).
        subprocess.check_call([str(py), "-m", "pip", "install", "torch", "torchvision", "safetensors", "numpy"])
    os.execv(str(py), [str(py), __file__, "--inside"])


def main() -> None:
    import torch
    import torchvision
    from safetensors.torch import save_file

    torch.set_num_threads(2)
    OUT.mkdir(parents=True, exist_ok=True)
    for name in ("squeezenet1_0", "squeezenet1_1"):
        torch.manual_seed(SEED)
        model = getattr(torchvision.models, name)(weights=None).eval()
        # torchvision's init leaves every bias at zero: give them values so the test checks them.
        with torch.no_grad():
            for mod in model.features.modules():
                if isinstance(mod, torch.nn.Conv2d):
                    mod.bias.uniform_(-0.1, 0.1)
        feats = {k: v.contiguous() for k, v in model.state_dict().items() if k.startswith("features.")}
        gen = torch.Generator().manual_seed(SEED + 1)
        x = torch.rand(1, 3, HEIGHT, WIDTH, generator=gen)
        with torch.no_grad():
            y = model.features(x)
        save_file(feats, str(OUT / f"{name}_features.safetensors"))
        save_file({"input": x.contiguous(), "expected": y.contiguous()}, str(OUT / f"{name}_io.safetensors"))
        print(f"{name}: {len(feats)} tensors, output {tuple(y.shape)}, |y| mean {y.abs().mean():.4f}, "
              f"torch {torch.__version__}, torchvision {torchvision.__version__}")


if __name__ == "__main__":
    if "--inside" in sys.argv:
        main()
    else:
        venv = Path(os.path.expanduser("~/.cache/uavsafe/torch-venv"))
        if "--venv" in sys.argv:
            venv = Path(sys.argv[sys.argv.index("--venv") + 1])
        try:
            import torch  # noqa: F401
            import torchvision  # noqa: F401
            import safetensors  # noqa: F401
            main()
        except ImportError:
            ensure_venv(venv)
