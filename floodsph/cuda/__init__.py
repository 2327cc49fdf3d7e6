"""The CUDA backend (physics.backend = "cuda"): the whole time step on an NVIDIA GPU through numba-cuda.

The kernels here are thin: each launches one thread per particle (or per wall, per buffer particle)
and calls the same ``inline="always"`` per-particle function as the CPU loop (physics/, nnps/,
integrate/, diagnostics.py), so the two backends compose one copy of the physics. What only the
device needs lives here: the device arrays, the counting sort by cell with atomics, prefix sums,
compaction, and reductions.
"""
