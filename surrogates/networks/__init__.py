"""Surrogate networks: the slice model, PatchGAN GradNorm and 2D3DGAN-SA (SPEC section 4)."""
