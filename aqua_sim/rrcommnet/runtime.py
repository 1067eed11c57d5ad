"""Where and how the network runs: device, mixed precision, memory layout, glibc's allocator.

Measured on 2-core CPUs (BENCHMARKS.md): channels-last 3D plus bfloat16 autocast is 2-3x
faster than fp32 where the CPU does bfloat16 in hardware (AVX-512 BF16 or AMX). Where oneDNN
only emulates it (AVX-512 without BF16, e.g. a Skylake-SP Xeon) bfloat16 is 2-3.5x slower than
fp32, and without oneDNN's bfloat16 kernels at all (AVX2 only, e.g. an AMD Zen 1 EPYC) over
100x slower, so CPU autocast is used only where the CPU has native bfloat16, and only when
asked for (``--bf16``): on an AVX-512 BF16 EPYC with torch 2.13 bfloat16 training crashed in
oneDNN or went to NaN (BENCHMARKS.md), so float32 is the CPU default.
glibc returning freed activation memory to the OS with ``munmap`` and faulting it back in on
the next step costs up to half the step time, which ``tune_glibc_malloc`` avoids. On CUDA,
autocast runs bfloat16 where the GPU supports it, else float16 with a gradient scaler.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os

import torch

# mallopt(3) parameters and values: never serve big blocks with mmap, never trim the heap top.
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
_TRIM_THRESHOLD_BYTES = 2**31 - 1  # mallopt takes an int; 2 GiB of slack is never reached per step
_malloc_tuned = False


def tune_glibc_malloc() -> bool:
    """Keep freed memory in the heap (as ``MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=...``).

    Called at run time through ``mallopt``, so no re-exec with environment variables is needed;
    DataLoader workers forked afterwards inherit it. Costs resident memory (about +40% at the
    full model's size). Returns False where glibc is not the allocator (nothing changes).
    """
    global _malloc_tuned
    if _malloc_tuned:
        return True
    if os.environ.get("AQUA_SIM_NO_MALLOC_TUNING"):
        return False
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    _malloc_tuned = bool(mallopt(_M_MMAP_MAX, 0)) and bool(
        mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_BYTES)
    )
    return _malloc_tuned


def set_threads(threads: int) -> None:
    """Torch's CPU threads; 0 keeps torch's default (one per core).

    On a shared machine fewer threads can be much faster: with other processes busy, a
    2-thread step of a small model waits on a descheduled thread at every parallel region
    (measured up to 70x slower than 1 thread on a loaded 2-core machine, BENCHMARKS.md).
    """
    if threads < 0:
        raise ValueError(f"--threads must be non-negative, got {threads}")
    if threads:
        torch.set_num_threads(threads)


def available_memory_bytes() -> int | None:
    """Memory this process can still take: Linux's ``MemAvailable``, capped by a cgroup v2
    limit where one is set (containers); None where neither can be read."""
    limits = []
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    limits.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limit = f.read().strip()
        if limit != "max":
            with open("/sys/fs/cgroup/memory.current") as f:
                limits.append(int(limit) - int(f.read().strip()))
    except (OSError, ValueError):
        pass
    return min(limits) if limits else None


def pick_device(requested: str = "auto") -> torch.device:
    """``auto`` is CUDA when present, else the CPU; ``cpu`` / ``cuda`` / ``cuda:N`` as given."""
    if requested == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(requested)
    except RuntimeError:
        device = None
    if device is None or device.type not in ("cpu", "cuda"):
        raise ValueError(f"--device {requested!r}: choose auto, cpu, cuda or cuda:N")
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda asked for, but torch sees no CUDA device")
    return device


def cpu_has_bf16_kernels() -> bool:
    """Whether oneDNN has bfloat16 kernels for this CPU (AVX-512 BW/VL/DQ or better on x86).

    Without them every bfloat16 convolution falls back to reference code: a batch-8 training
    step of ``rrcommnet-cpu`` took 166 s against 1.3 s in fp32 on an AVX2-only 2-core EPYC.
    """
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # a private probe; assume the worst without it
        return False


def cpu_has_native_bf16() -> bool:
    """Whether the CPU computes bfloat16 in hardware (x86 AVX-512 BF16 or AMX), where bfloat16
    autocast pays off; oneDNN's emulation on other AVX-512 CPUs is slower than float32."""
    probes = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    try:
        return any(bool(getattr(torch.cpu, name, lambda: False)()) for name in probes)
    except RuntimeError:  # private probes; assume the worst when one fails
        return False


def autocast_dtype(device: torch.device, *, cpu_bf16: bool) -> torch.dtype | None:
    """The autocast dtype, or None for plain fp32: always mixed precision on CUDA; on a CPU
    bfloat16 when asked for (``cpu_bf16``) and the CPU has native bfloat16 with oneDNN's
    kernels for it."""
    if device.type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
    use_bf16 = cpu_bf16 and cpu_has_native_bf16() and cpu_has_bf16_kernels()
    return torch.bfloat16 if use_bf16 else None


def autocast(device: torch.device, dtype: torch.dtype | None):
    if dtype is None:
        return contextlib.nullcontext()
    return torch.autocast(device_type=device.type, dtype=dtype)


def prepare_model(
    model: torch.nn.Module, device: torch.device, *, channels_last: bool
) -> torch.nn.Module:
    model = model.to(device)
    if device.type == "cuda":
        torch.backends.cudnn.benchmark = True  # fixed input sizes: let cuDNN pick its kernels
    if channels_last:
        model = model.to(memory_format=torch.channels_last_3d)
    return model
