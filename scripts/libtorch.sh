# Sourced by scripts/uavsafe and .ci/run: the PyTorch venv whose libtorch burn's tch backend links.
# PyTorch 2.9 (tch 0.22 is made for libtorch 2.9; its version check wants 2.9.0 exactly, 2.9.1 is the
# same ABI). PyPI's wheel imports only with its CUDA wheels (about 6.7 GB installed); it runs on the CPU.
TORCH_VERSION=2.9.1
TORCH_VENV="${UAVSAFE_CACHE:-$HOME/.cache/uavsafe}/torch29-venv"

# Whether the venv has a torch that imports.
have_torch() { "$TORCH_VENV/bin/python" -c 'import torch' 2>/dev/null; }

# Creates the venv and installs PyTorch into it; pip's arguments after the package (e.g. --quiet).
install_torch() {
  mkdir -p "$(dirname "$TORCH_VENV")" && python3 -m venv "$TORCH_VENV" &&
    "$TORCH_VENV/bin/pip" install --disable-pip-version-check "torch==$TORCH_VERSION" "$@"
}

# Runs a command (a cargo build or test with --features tch) with torch-sys pointed at the venv's
# libtorch, and libtorch's folder on the loader path for test binaries, which carry no run path (only
# the uavsafe binary's build script records one).
with_libtorch() {
  local lib
  lib=$("$TORCH_VENV/bin/python" -c 'import os, torch; print(os.path.join(os.path.dirname(torch.__file__), "lib"))') &&
    PATH="$TORCH_VENV/bin:$PATH" LIBTORCH_USE_PYTORCH=1 LIBTORCH_BYPASS_VERSION_CHECK=1 \
      LD_LIBRARY_PATH="$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$@"
}
