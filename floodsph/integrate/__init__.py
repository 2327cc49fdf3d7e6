"""Time integration: the symplectic predictor-corrector and the variable time step."""
