"""Case geometry and building: fluid blocks and wall layers turned into a ParticleSet."""
