"""floodsph: weakly compressible SPH for urban flooding."""

import os

# Numba's OpenMP threads busy-wait ~300 000 spins at every barrier by default; when another
# process competes for the cores (two runs at once, a test suite beside a run) that made steps
# 10-20x slower here. A short spin costs nothing measurable on an idle machine (bench at 20 000
# particles: 2.2-2.6 M particle-steps/s either way) and keeps a shared machine usable. Set
# GOMP_SPINCOUNT or OMP_WAIT_POLICY yourself to choose otherwise; it must happen before the first
# parallel kernel runs, hence here.
if "OMP_WAIT_POLICY" not in os.environ:
    os.environ.setdefault("GOMP_SPINCOUNT", "10000")

__version__ = "0.1.0"
