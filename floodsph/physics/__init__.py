"""Physics: kernel, equation of state, pair terms (continuity, momentum, viscosity, diffusion), walls."""
