"""floodsph: weakly compressible SPH for urban flooding."""

__version__ = "0.1.0"
