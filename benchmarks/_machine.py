"""Machine description shared by the benchmark scripts (run as `python benchmarks/<name>.py`)."""

from __future__ import annotations

import platform
import subprocess


def cpu_model() -> str:
    """``lscpu`` model name (or the platform's processor string)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown"


def vector_isa() -> str:
    """The widest double-precision vector ISA the CPU reports: AVX-512, AVX2+FMA, AVX, SSE2.

    From LLVM's host feature list (what numba compiles for), so it is the ISA the kernel can
    use, not only what the kernel of the OS exposes.
    """
    try:
        import llvmlite.binding as llvm

        has = {name for name, on in llvm.get_host_cpu_features().items() if on}
    except Exception:  # pragma: no cover - llvmlite always there with numba
        has = set()
    if "avx512f" in has:
        return "AVX-512 (512-bit, FMA)"
    if "avx2" in has and "fma" in has:
        return "AVX2 + FMA (256-bit)"
    if "avx" in has:
        return "AVX (256-bit)"
    return "SSE2 (128-bit)"


def blas_core() -> str:
    """The kernel family numpy's OpenBLAS chose for this CPU (``Haswell``, ``SkylakeX``, ...).

    It sets what the DGEMM yardstick means: OpenBLAS's Haswell kernels use 256-bit FMA even on
    a CPU with AVX-512, so on such a CPU DGEMM runs at half of its 512-bit FMA peak.
    "unknown" where numpy is not linked to a bundled OpenBLAS.
    """
    import ctypes
    import glob
    import os

    import numpy as np

    here = os.path.dirname(np.__file__)
    for path in sorted(glob.glob(os.path.join(here, "..", "numpy.libs", "*openblas*"))):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                     "openblas_get_corename64_", "openblas_get_corename"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                return f"OpenBLAS {fn().decode()}"
    return "unknown"


def llvm_cpu() -> str:
    """The CPU LLVM compiles for (numba's target, e.g. ``znver5``, ``rocketlake``)."""
    try:
        import llvmlite.binding as llvm

        return str(llvm.get_host_cpu_name())
    except Exception:  # pragma: no cover - llvmlite always there with numba
        return "unknown"


def dgemm_gflops(n: int = 2048, repeats: int = 5) -> dict[str, float]:
    """The machine's demonstrated double-precision rate: numpy's DGEMM (all BLAS threads).

    ``C = A @ B`` for n × n float64 matrices, 2n³ flops per product; median and best of
    ``repeats`` after a warm-up product. This is the yardstick the ride kernel's flop rate is
    quoted against (same run, same load).
    """
    import statistics
    import time

    import numpy as np

    rng = np.random.default_rng(0)
    a = rng.random((n, n))
    b = rng.random((n, n))
    a @ b
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - t0)
    flops = 2.0 * n**3
    return {"n": float(n), "median_gflops": flops / statistics.median(times) / 1e9,
            "best_gflops": flops / min(times) / 1e9}
