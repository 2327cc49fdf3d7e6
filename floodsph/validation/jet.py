"""Lateral spread of the dyed jet at the free surface (study problem 2, the jet tank).

Definition (the SPH counterpart of the interFoam reference ``vof/jet_tank_spread.csv``, whose
``spread_surface_m`` is max |x − x0| over cells with dye > 0.1, α > 0.5 and centre
y ≥ η(x) − 0.03 m, η the topmost α = 0.5 crossing of the cell column):

    spread = max |x_i − x_jet|  over the FLUID particles i with tracer_i > 0 (the dye: jet-inlet
             particles carry tracer 1) and z_i ≥ η(x_i) − layer,

where η(x) is the free-surface height of the same frame by the fluid-fraction threshold method
(:func:`floodsph.analysis.surface.free_surface_profile`, ``method="threshold"``, the analogue of
interFoam's α = 0.5 contour) evaluated at the particle's x by linear interpolation between the
profile stations, ``x_jet`` = 0.6 m (the slot centre) and ``layer`` = 0.03 m (the reference's top
layer; 12 particle spacings at the case's Δl = 2.5 mm). Particle positions are used as they are
(as the reference uses cell centres). Where η is NaN (a dry line) no particle there qualifies.
No qualifying particle (the dye has not reached the surface layer yet) gives NaN.

``spread_any`` is the same maximum over every dyed fluid particle (the reference's ``spread_max_m``).
"""

from __future__ import annotations

import numpy as np

from floodsph.particles import KIND_FLUID

X_JET = 0.6  #: slot centre of the built-in jet-tank case [m]
LAYER = 0.03  #: depth of the surface layer of the interFoam reference definition [m]


def surface_layer_mask(pos, tracer, kind, x_eta, eta, layer: float = LAYER) -> np.ndarray:
    """Boolean mask of the dyed fluid particles within ``layer`` [m] of the local free surface:
    kind = fluid, tracer > 0 and z ≥ η(x) − layer, η interpolated linearly in x from the profile
    (``x_eta`` stations [m], ``eta`` heights [m], NaN = dry: such particles are excluded)."""
    pos = np.asarray(pos, dtype=np.float64)
    tracer = np.asarray(tracer)
    kind = np.asarray(kind)
    x_eta = np.asarray(x_eta, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    if x_eta.shape != eta.shape or x_eta.ndim != 1 or x_eta.size < 1:
        raise ValueError("x_eta and eta must be 1-D arrays of the same length (≥ 1)")
    if not layer >= 0:
        raise ValueError(f"layer must be ≥ 0, got {layer}")
    order = np.argsort(x_eta, kind="stable")
    x_eta, eta = x_eta[order], eta[order]
    dyed = (kind == KIND_FLUID) & (tracer > 0)
    x, z = pos[:, 0], pos[:, -1]
    # np.interp spreads a NaN station over its neighbour intervals: a particle next to a dry line is dropped
    eta_at = np.interp(x, x_eta, eta) if eta.size > 1 else np.full(x.shape, eta[0])
    with np.errstate(invalid="ignore"):
        near = z >= eta_at - layer
    return dyed & near & np.isfinite(eta_at)


def jet_spread(pos, tracer, kind, x_eta, eta, x_jet: float = X_JET, layer: float = LAYER) -> float:
    """Lateral spread of the dye at the free surface [m]: max |x − x_jet| over the particles of
    :func:`surface_layer_mask`; NaN if there is none (see the module docstring)."""
    mask = surface_layer_mask(pos, tracer, kind, x_eta, eta, layer)
    if not mask.any():
        return float("nan")
    return float(np.max(np.abs(np.asarray(pos, dtype=np.float64)[mask, 0] - x_jet)))


def spread_any(pos, tracer, kind, x_jet: float = X_JET) -> float:
    """max |x − x_jet| over every dyed fluid particle, at any depth [m]; NaN if there is none."""
    pos = np.asarray(pos, dtype=np.float64)
    dyed = (np.asarray(kind) == KIND_FLUID) & (np.asarray(tracer) > 0)
    if not dyed.any():
        return float("nan")
    return float(np.max(np.abs(pos[dyed, 0] - x_jet)))
