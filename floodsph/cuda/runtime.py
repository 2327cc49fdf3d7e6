"""numba-cuda at run time: is a device there, which one, the simulator, and the launch conventions.

``NUMBA_ENABLE_CUDASIM=1`` (set before numba is first imported) runs every kernel on the CUDA
simulator, on the CPU: the tests use it where no GPU is present. Under the simulator the device
arrays are Python wrappers, so a kernel hands the shared per-particle functions (which are CPU
Numba functions) the NumPy arrays inside them (:func:`arr`); on a GPU :func:`arr` is the identity
and compiles away.
"""

from __future__ import annotations

import os

from numba import njit

#: threads per block of every per-particle kernel
THREADS = 128

#: whether kernels run on numba-cuda's simulator (no GPU needed, slow: tiny cases only)
SIMULATOR = os.environ.get("NUMBA_ENABLE_CUDASIM", "0") == "1"


class CudaUnavailable(RuntimeError):
    """No usable CUDA device: the message says why and what to do."""


def cuda_module():
    """``numba.cuda`` (numba-cuda's), or :class:`CudaUnavailable` saying how to install it."""
    try:
        from numba import cuda
    except ImportError as exc:  # pragma: no cover - numba-cuda is a dependency
        raise CudaUnavailable(f"numba-cuda is not installed ({exc}): pip install 'numba-cuda[cu13]'") from exc
    return cuda


def device_status() -> tuple[bool, str]:
    """(usable, description): the device's name and compute capability, or why there is none."""
    try:
        cuda = cuda_module()
    except CudaUnavailable as exc:
        return False, str(exc)
    if SIMULATOR:
        return True, "CUDA simulator (NUMBA_ENABLE_CUDASIM=1: kernels run on the CPU, for tests)"
    try:
        if not cuda.is_available():
            return False, "no CUDA driver or device found (numba.cuda.is_available() is False)"
        dev = cuda.get_current_device()
        name = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
        cc = ".".join(str(v) for v in dev.compute_capability)
        return True, f"{name} (compute capability {cc})"
    except Exception as exc:  # driver present but unusable: report it, do not crash
        return False, f"the CUDA driver could not open a device: {exc}"


def require_device() -> str:
    """The device description, or :class:`CudaUnavailable` with a message a user can act on."""
    ok, text = device_status()
    if not ok:
        raise CudaUnavailable(f"physics.backend = \"cuda\" needs an NVIDIA GPU: {text}. Run with --backend cpu "
                              "(the default), or set NUMBA_ENABLE_CUDASIM=1 to try the CUDA path on the simulator")
    return text


def blocks(n: int) -> int:
    """Blocks of :data:`THREADS` threads covering ``n`` items (at least one)."""
    return max(1, (int(n) + THREADS - 1) // THREADS)


if SIMULATOR:
    def arr(x):
        """The NumPy array inside a simulator device array (what the CPU Numba functions can take)."""
        return getattr(x, "_ary", x)
else:
    @njit(inline="always", cache=True)
    def arr(x):
        """On a GPU, the device array itself (the shared functions compile for the CUDA target)."""
        return x
