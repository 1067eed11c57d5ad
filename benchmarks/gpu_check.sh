#!/usr/bin/env bash
# The GPU path in one short run (8 minutes or less on one GPU): rendering frames/s (GL alone and
# end to end) with MUJOCO_GL=egl, one training step and one 10-crop inference of a 64-frame
# chunk for rrcommnet and rrcommnet-skip, and peak GPU memory (see benchmarks/gpu_check.py).
#
#   benchmarks/gpu_check.sh            # on a machine with an NVIDIA GPU and a CUDA build of torch
#   benchmarks/gpu_check.sh --tiny     # a dry run at a tiny size, on any machine (figures mean nothing)
#
# PY picks the interpreter (default: .venv/bin/python, else python3); GPU_CHECK_TIMEOUT_S the limit.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-}
if [ -z "$PY" ]; then
  if [ -x .venv/bin/python ]; then PY=.venv/bin/python; else PY=python3; fi
fi
export MUJOCO_GL=${MUJOCO_GL:-egl}
export PYOPENGL_PLATFORM=${PYOPENGL_PLATFORM:-$MUJOCO_GL}
if command -v nvidia-smi >/dev/null 2>&1; then
  nvidia-smi --query-gpu=index,name,memory.total,driver_version --format=csv,noheader
else
  echo "no nvidia-smi on this machine"
fi
exec timeout --signal=INT "${GPU_CHECK_TIMEOUT_S:-480}" "$PY" benchmarks/gpu_check.py "$@"
