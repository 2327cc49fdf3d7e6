"""PhysicsConstants: the resolved numerical and physical constants of one run (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass

DENSITY_DIFFUSION_MODES = ("none", "molteni", "fourtakas")
VISCOSITY_MODES = ("artificial", "laminar", "laminar_sps")
#: the pair scheme of the pressure and continuity terms (pair_terms.py)
SCHEMES = ("wcsph", "riemann")


@dataclass(frozen=True)
class PhysicsConstants:
    """Everything the force and integration kernels need, resolved once before the run.

    dim: spatial dimension; dx: particle spacing Δl [m]; h: smoothing length [m]
    (h = coef_h·√dim·Δl, METHOD.md); rho0 [kg/m³]; gamma: Tait exponent; c0: numerical sound speed
    [m/s]; alpha: Monaghan artificial-viscosity coefficient; gravity [m/s²] (vector, last axis up);
    density_diffusion: "none" | "molteni" | "fourtakas"; delta: δ-SPH coefficient; cfl: Courant
    number of the variable time step; wall_viscosity: factor on the artificial viscosity of fluid–wall
    pairs (1: as fluid–fluid pairs, the study's configuration; 0: none), and on the laminar and SPS
    terms of fluid–wall pairs (1: no-slip, 0: free slip); viscosity: "artificial" (Monaghan Π with α,
    the study's configuration) | "laminar" (Lo & Shao 2002 with ν0 = nu [m²/s], α not applied) |
    "laminar_sps" (laminar plus the SPS eddy viscosity of Dalrymple & Rogers 2006 with the
    Smagorinsky constant sps_smagorinsky = C_s and the blending constant sps_blin = C_I); scheme: "wcsph"
    (the pressure and continuity terms of eqs. 6–7 with Π and δ-SPH) | "riemann" (Zhang, Hu & Adams 2017:
    both from a pair Riemann problem, no Π and no δ-SPH; pair_terms.py).
    """

    dim: int
    dx: float
    h: float
    rho0: float
    gamma: float
    c0: float
    alpha: float
    gravity: tuple[float, ...]
    density_diffusion: str = "none"
    delta: float = 0.1
    cfl: float = 0.2
    wall_viscosity: float = 1.0
    viscosity: str = "artificial"
    nu: float = 1.0e-6
    sps_smagorinsky: float = 0.12
    sps_blin: float = 0.0066
    scheme: str = "wcsph"

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.viscosity not in VISCOSITY_MODES:
            raise ValueError(f"viscosity must be one of {VISCOSITY_MODES}, got {self.viscosity!r}")
        if self.density_diffusion not in DENSITY_DIFFUSION_MODES:
            raise ValueError(
                f"density_diffusion must be one of {DENSITY_DIFFUSION_MODES}, got {self.density_diffusion!r}"
            )
        if len(self.gravity) != self.dim:
            raise ValueError(f"gravity has {len(self.gravity)} components, expected {self.dim}")

    @property
    def B(self) -> float:
        """Tait stiffness B = c0² ρ0 / γ [Pa] (study eq. 12)."""
        return self.c0 * self.c0 * self.rho0 / self.gamma

    @property
    def eta2(self) -> float:
        """Regularisation η² = 0.01 h² [m²] of the viscosity and diffusion denominators."""
        return 0.01 * self.h * self.h

    @property
    def g(self) -> float:
        """Magnitude of gravity [m/s²]."""
        return math.sqrt(sum(c * c for c in self.gravity))

    @property
    def particle_volume(self) -> float:
        """Initial particle volume Δl^dim [m^dim]."""
        return self.dx**self.dim


def smoothing_length(dx: float, dim: int, coef_h: float) -> float:
    """h = coef_h · √dim · Δl [m]; coef_h = 1 gives the study's h = √2 Δl in 2D."""
    return coef_h * math.sqrt(dim) * dx


def support_layers(h: float, dx: float) -> int:
    """Fewest particle layers of spacing ``dx`` [m] whose thickness covers the kernel support 2h [m]:
    ceil(2h/dx) (to 1e-9 relative, so an exact multiple needs no extra layer)."""
    return math.ceil(2.0 * h / dx - 1e-9)


def sound_speed(coef_sound: float, g: float, depth_max: float, speed_max: float = 0.0) -> float:
    """c0 = coef_sound · max(√(g H_max), U_max) [m/s] (METHOD.md, keeps Mach ≲ 0.1)."""
    return coef_sound * max(math.sqrt(g * depth_max), speed_max)
