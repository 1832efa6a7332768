#!/usr/bin/env bash
# The benchmarks on one CUDA GPU, within about 8 minutes: the training step (eager
# float32, bf16 and fp16 autocast, compiled networks; the paper's size, B=4 and B=16)
# and the layers against Kornia. Prints the Markdown tables; run from the repository
# root in an environment with a CUDA build of torch and the project installed
# (pip install -e ".[dev]").
set -euo pipefail
cd "$(dirname "$0")/.."
python - <<'PY'
import torch
assert torch.cuda.is_available(), "bench_gpu.sh needs a CUDA GPU"
print(f"# {torch.cuda.get_device_name()} (torch {torch.__version__}, CUDA {torch.version.cuda})")
PY
variants="eager fp32,channels_last,fused Adam,bf16 autocast,bf16 + channels_last,fp16 autocast + scaler,compiled + bf16"
for batch in 4 16; do
    echo
    echo "## training step, 128x416, B=${batch}, full-width networks"
    timeout 240 python -m benchmarks.bench_step --device cuda --batch "$batch" --repeats 10 --variants "$variants"
done
echo
echo "## layers against Kornia, B=4, 1x128x416"
timeout 150 python -m benchmarks.bench_normals --device cuda --repeats 50 --skip-plane-fit-compile
