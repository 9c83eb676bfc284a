#!/usr/bin/env bash
# Creates the training virtualenv at <repo>/.venv (gitignored) with pinned versions.
#
# PyPI only hosts the CUDA build of torch for linux x86_64 (~900 MB wheel + ~3 GB of nvidia-*
# wheels, ~6.7 GB installed, ~2 min here). torch 2.8.0 cannot be imported without them
# (it preloads libcublas), so the full install is used; training runs on CPU only.
#
# Usage: services/detection/training/setup_venv.sh            (idempotent)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"

TORCH_VER=2.8.0
PINS=(
  "numpy==2.2.6"
  "pillow==11.3.0"
  "onnx==1.19.1"
  "onnxruntime==1.22.1"
  # requirements of torch 2.8.0 (pinned for reproducibility; the nvidia-* ones follow torch)
  "filelock==3.19.1" "typing-extensions==4.15.0" "sympy==1.14.0" "mpmath==1.3.0"
  "networkx==3.5" "jinja2==3.1.6" "MarkupSafe==3.0.2" "fsspec==2025.9.0"
)

if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
PY="$VENV/bin/python"
"$PY" -m pip install -q --upgrade "pip==25.2"
"$PY" -m pip install -q "${PINS[@]}"
if ! "$PY" -c "import torch; assert torch.__version__.startswith('$TORCH_VER')" 2>/dev/null; then
  "$PY" -m pip install -q "torch==$TORCH_VER"
fi
"$PY" -c "import torch, onnx, onnxruntime, numpy, PIL; print('torch', torch.__version__, '| onnx', onnx.__version__, '| ort', onnxruntime.__version__, '| numpy', numpy.__version__, '| pillow', PIL.__version__)"
