"""Sewer ↔ street exchange through a manhole: the weir/orifice law of Rubinato et al. (2017), its regimes, relaxation and caps.

Notation (docs/METHOD.md, "Coupling with a drainage network"): H1 sewer head at the node [m], H2
water level over the manhole [m] (the street's free surface averaged over the opening; H2 = Z on a
dry street), Z crest (street level at the manhole) [m], h_s = H2 − Z, A manhole area [m²], w its
perimeter [m]. The discharge Q [m³/s] is signed: > 0 from the sewer up to the street, < 0 from
the street down into the sewer. All heights are in one vertical frame.

Regimes (Rubinato et al. 2017, J. Hydrol. 552:421–432, eqs. 1, 2, 4; coefficients of their Table 3):

- sewer → street, H1 > H2: orifice, Q = C_o A √(2g (H1 − H2)), H2 = Z on a dry street    (eq. 4)
- street → sewer, H1 ≤ Z:   free weir, |Q| = ⅔ C_w w √(2g) h_s^{3/2}                     (eq. 1)
- street → sewer, Z < H1 < H2: submerged weir, |Q| = C_sw w √(2g) h_s √(H2 − H1)          (eq. 2)

Two choices make Q a continuous function of (H1, H2), which the published equations are not:

- **Free → submerged.** With the calibrated coefficients, eq. 2 at H1 = Z gives 0.056/0.36 of eq. 1
  (their measurements drop as steeply: S2 at H1 ≈ Z carries a quarter of S1's discharge at the
  same h_s). Over a head band ε above the crest the two are blended linearly,
  |Q| = (1 − φ) eq. 1 + φ eq. 2 with φ = clip((H1 − Z)/min(ε, h_s), 0, 1). The band is ε = 1 mm by
  default, the head tolerance between regimes of the dual-drainage codes; it shrinks to h_s when
  the water is shallower than that, so that φ = 1 and Q = 0 at H1 = H2.
- **Weir → orifice on deep water.** A weir over a deep street becomes an orifice: the street → sewer
  discharge is the smaller of the weir law above and the orifice C_o A √(2g (H2 − max(H1, Z))).
  The smaller of two continuous laws is continuous. The switch falls at h_s ≈ 0.46 A/w with the
  default coefficients, near itzi's switch at h_s = A/w.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: regime codes of :func:`exchange_regime` (the ``regime`` column of exchange.csv)
REGIME_NONE = 0  #: no exchange: dry street and sewer below the street's level
REGIME_ORIFICE_UP = 1  #: sewer → street, eq. 4
REGIME_FREE_WEIR = 2  #: street → sewer, sewer below the crest, eq. 1
REGIME_SUBMERGED_WEIR = 3  #: street → sewer, sewer above the crest, eq. 2 (with the blend band)
REGIME_ORIFICE_DOWN = 4  #: street → sewer through the full opening (deep water)
REGIME_NAMES = {REGIME_NONE: "none", REGIME_ORIFICE_UP: "orifice_up", REGIME_FREE_WEIR: "free_weir",
                REGIME_SUBMERGED_WEIR: "submerged_weir", REGIME_ORIFICE_DOWN: "orifice_down"}


@dataclass(frozen=True)
class ExchangeLaw:
    """Coefficients of the exchange law; defaults are Rubinato et al. (2017), Table 3.

    ``orifice`` C_o, ``free_weir`` C_w, ``submerged_weir`` C_sw (dimensionless), ``transition_head_m``
    ε [m], the blend band between the free and the submerged weir, ``g`` [m/s²]. One C_o serves the
    wet and the dry street: Rubinato's 0.167 (wet, S3) and 0.160 (dry, S4) lie within each other's
    confidence bounds, and two would make the upward discharge jump up as the street gets wet.
    """

    orifice: float = 0.167
    free_weir: float = 0.54
    submerged_weir: float = 0.056
    transition_head_m: float = 1e-3
    g: float = 9.81

    def __post_init__(self):
        for name in ("orifice", "free_weir", "submerged_weir", "transition_head_m", "g"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ExchangeLaw.{name} must be a finite number > 0, got {value!r}")

    def discharge(self, head_sewer, level_street, crest, area, perimeter):
        """Signed discharge Q [m³/s] (> 0 up into the street) for sewer head H1, street level H2 and
        crest Z [m], manhole area A [m²] and perimeter w [m]; NumPy arrays (one entry per manhole) or
        floats. A street level below the crest counts as a dry street (H2 = Z)."""
        return exchange(head_sewer, level_street, crest, area, perimeter, self)[0]

    def regime(self, head_sewer, level_street, crest, area, perimeter):
        """The regime code (REGIME_*) at the same arguments as :meth:`discharge`."""
        return exchange(head_sewer, level_street, crest, area, perimeter, self)[1]


def exchange(head_sewer, level_street, crest, area, perimeter, law: ExchangeLaw = ExchangeLaw()):
    """(Q [m³/s], regime code) of :class:`ExchangeLaw` at sewer head H1, street level H2, crest Z [m],
    area A [m²] and perimeter w [m] (arrays broadcast together; floats give 0-d arrays)."""
    h1, h2, z, a, w = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in
                                            (head_sewer, level_street, crest, area, perimeter)))
    h2 = np.maximum(h2, z)  # the street cannot drain below its own bed
    hs = h2 - z
    root2g = math.sqrt(2.0 * law.g)
    q = np.zeros(h1.shape)
    regime = np.full(h1.shape, REGIME_NONE, dtype=np.int8)

    up = h1 > h2  # eq. 4: sewer → street
    q[up] = law.orifice * a[up] * root2g * np.sqrt(h1[up] - h2[up])
    regime[up] = REGIME_ORIFICE_UP

    down = ~up & (hs > 0.0)
    h1d, h2d, zd, hsd, ad, wd = h1[down], h2[down], z[down], hs[down], a[down], w[down]
    free = (2.0 / 3.0) * law.free_weir * wd * root2g * hsd**1.5  # eq. 1
    submerged = law.submerged_weir * wd * root2g * hsd * np.sqrt(np.maximum(h2d - h1d, 0.0))  # eq. 2
    band = np.minimum(law.transition_head_m, hsd)
    phi = np.clip((h1d - zd) / band, 0.0, 1.0)
    weir = (1.0 - phi) * free + phi * submerged
    orifice = law.orifice * ad * root2g * np.sqrt(np.maximum(h2d - np.maximum(h1d, zd), 0.0))
    q[down] = -np.minimum(weir, orifice)
    regime[down] = np.where(orifice < weir, REGIME_ORIFICE_DOWN,
                            np.where(h1d > zd, REGIME_SUBMERGED_WEIR, REGIME_FREE_WEIR))
    return q, regime


@dataclass
class ExchangeLimiter:
    """The stabilisation of an explicit exchange (itzi, LISFLOOD-SWMM, coupled ANUGA), per manhole.

    ``relaxation`` r: Q = r Q_law + (1 − r) Q_previous (default 0.8); on a change of sign the relaxed
    value is halved. Then the caps over the exchange interval Δt [s]: upward by what the node can give
    (its stored volume plus its inflow over Δt: SWMM accepts any negative inflow and its continuity
    then degrades silently), downward by the water standing over the opening.
    """

    relaxation: float = 0.8

    def __post_init__(self):
        if not (0.0 < self.relaxation <= 1.0):
            raise ValueError(f"ExchangeLimiter.relaxation must be in (0, 1], got {self.relaxation!r}")

    def limit(self, q_law, q_previous, dt, node_volume, node_inflow, street_volume):
        """The discharge [m³/s] to exchange over the next ``dt`` s, from the law's ``q_law`` and the last
        exchanged ``q_previous`` [m³/s]; ``node_volume`` [m³] and ``node_inflow`` [m³/s] of each sewer
        node, ``street_volume`` [m³] of water over each opening."""
        q_law, q_prev = np.asarray(q_law, dtype=float), np.asarray(q_previous, dtype=float)
        if not (dt > 0):
            raise ValueError(f"the exchange interval must be > 0 s, got {dt!r}")
        q = self.relaxation * q_law + (1.0 - self.relaxation) * q_prev
        q = np.where(q * q_prev < 0.0, 0.5 * q, q)  # damp a change of direction
        up_cap = np.maximum(np.asarray(node_volume, dtype=float) + np.asarray(node_inflow, dtype=float) * dt, 0.0) / dt
        down_cap = np.maximum(np.asarray(street_volume, dtype=float), 0.0) / dt
        return np.clip(q, -down_cap, up_cap)
