#!/usr/bin/env bash
# One-command GPU check of issue 11 for a session that is lent a GPU machine (< 8 minutes on one
# H100): the warp backend's CUDA tests and GPU benchmarks, results under $OUT.
#
# Prepare first on the CPU machine: bash benchmarks/gpu_wheels.sh, and carry the parts over (its
# header says how). Then: run(command="bash benchmarks/gpu_check.sh", timeout_s=540).
#
# 1. the warp backend's own loop at N = 1,024 / 4,096 / 16,384 on T2(D) with full sensing (LiDAR
#    360 beams + depth camera), torch + MuJoCo Warp only   (target: >= 1e5 env steps/s at 4,096)
# 2. the CUDA parity test (MJWarp on the GPU against MuJoCo C), when TorchRL imports there
# 3. the env on backend=warp, device=cuda, when TorchRL imports there (the env's own tensors are
#    not all device-resident yet: this row may fail; its error is kept in $OUT)
# 4. the walker inputs on CUDA (bench_walkers.py; the detector's CUDA test runs in 2)
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-/tmp/tentarl-gpu-out}
mkdir -p "$OUT"
W=/tmp/tentarl-gpu
exec > >(tee "$OUT/gpu_check.log") 2>&1
if ! python3 -c "import mujoco_warp" 2>/dev/null; then
  if ls "$W"/blob.* >/dev/null 2>&1; then
    cat "$W"/blob.* | tar -C "$W" -xf - \
      && python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site "$W"/wheels/*.whl \
      || { echo "installing the carried wheels failed"; exit 2; }
    export PYTHONPATH=/tmp/site
  else
    echo "mujoco_warp is missing and no carried wheels in $W: run benchmarks/gpu_wheels.sh here and carry the parts"; exit 2
  fi
fi
export PYTHONPATH="${PYTHONPATH:+$PYTHONPATH:}$PWD" PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
python3 - <<'PY'
import torch, mujoco, warp, mujoco_warp
print("torch", torch.__version__, "cuda", torch.cuda.is_available(), "| mujoco", mujoco.__version__,
      "| warp", warp.__version__, "| mujoco_warp", getattr(mujoco_warp, "__version__", "?"))
PY
echo "== 1. warp backend loop (no TorchRL)"
timeout 300 python3 benchmarks/bench_env.py --backend warp --device cuda --physics-only --map t2d \
  --sizes 1024 4096 16384 --steps 50 | tee "$OUT/bench_physics.txt"
if python3 -c "import torchrl, tensordict, pytorch_kinematics, hydra" 2>/dev/null; then
  echo "== 2. CUDA tests: parity, no sync in a step, a reset or a collector batch"
  timeout 200 python3 -m pytest -q -p no:cacheprovider -m cuda tests/test_warp_backend.py tests/test_device_resident.py tests/test_people_detector.py | tee "$OUT/cuda_tests.txt"
  echo "== 3. env on backend=warp device=cuda"
  timeout 120 python3 benchmarks/bench_env.py --backend warp --device cuda --sizes 1024 4096 --steps 30 \
    | tee "$OUT/bench_env_cuda.txt"
  echo "== 4. the walker inputs (truth, lidar, lidar_map) on CUDA"
  timeout 90 python3 benchmarks/bench_walkers.py --device cuda --sizes 256 1024 4096 --walkers 30 --repeats 20 \
    | tee "$OUT/bench_walkers_cuda.txt"
else
  echo "== 2-3 skipped: TorchRL / tensordict / pytorch-kinematics / hydra do not import here (torch $(python3 -c 'import torch; print(torch.__version__)'))"
fi
echo "done"
