# PatchGAN GradNorm grown from 64^3 to 128^3 (progressive growing, Karras et al. 2018): the 64^3
# generator (frozen unless train_base) plus a learnt 128^3 residual that starts at zero, so that
# before its first step the model is the 64^3 one resized. Train it warm-started from a 64^3
# PatchGAN: `python train.py model=patchgan_grown data.resolution=128 init_from=checkpoints/patchgan/model.ckpt`
defaults:
  - patchgan
  - _self_
name: patchgan_grown
generator:
  _target_: surrogates.networks.grown.GrownPatchGANGenerator
  resolution: ${data.resolution}
  base_resolution: 64
  head_channels: 8
  train_base: false
  masked_resize: false   # true: resize the base's field without its solid voxels (the mask is saved with the weights)
loss:
  adversarial: 0.0   # a fresh 128^3 discriminator wins and wrecks the wake (docs/findings.md, native 128^3)
