"""Surrogate networks: the slice model, PatchGAN GradNorm and 2D3DGAN-SA (paper section 5)."""
