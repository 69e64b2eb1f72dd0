# 2D3DGAN-SA grown from 64^3 to 128^3 (progressive growing, as patchgan_grown): the 64^3
# 2D3DGAN-SA generator plus a learnt 128^3 residual that starts at zero, so that before its first
# step the model is the 64^3 one resized; the attention runs at the base's R/8 and R/4 only.
# Train it warm-started from a 64^3 2D3DGAN-SA:
# `python train.py model=gan2d3d_sa_grown data=rans init_from=checkpoints/gan2d3d_sa/model.ckpt`
defaults:
  - gan2d3d_sa
  - _self_
name: gan2d3d_sa_grown
generator:
  _target_: surrogates.networks.grown.GrownGan2D3DGenerator
  resolution: ${data.resolution}
  base_resolution: 64
  head_channels: 8
  train_base: false
  masked_resize: false
loss:
  adversarial: 0.0   # a fresh 128^3 discriminator wins and wrecks the wake (as for patchgan_grown)
