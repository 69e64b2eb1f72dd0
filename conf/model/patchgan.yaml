# Regularised PatchGAN GradNorm (3D), paper section 5, model 2
_target_: surrogates.models.gan.VolumeGAN
_recursive_: false
name: patchgan
resolution: ${data.resolution}
paper_batch_size: 4
generator:
  _target_: surrogates.networks.patchgan.PatchGANGenerator
  resolution: ${data.resolution}
  latent_dim: 128
  embed_dim: 64
  slice_vector_dim: 512
  encoder_width: 16
  encoder_max_width: 128
  token_map_size: 16
  bottleneck_dim: 256
  start_channels: 16
  base_channels: 64
  min_channels: 8
  film_blocks: 3
  cross_attention: true
  attention_heads: 4
  checkpoint_activations: false   # true: recompute activations in backward (128^3 in 16 GB; slower)
discriminator:
  _target_: surrogates.networks.patchgan.PatchDiscriminator3D
  resolution: ${data.resolution}
  base_channels: 16
  max_channels: 128
  attention_resolution: 8
  spectral: true
optimizer_g: {_target_: torch.optim.Adam, lr: 2.0e-4, betas: [0.0, 0.99]}
optimizer_d: {_target_: torch.optim.Adam, lr: 2.0e-4, betas: [0.0, 0.99]}
loss:
  adversarial: 1.0
  mse: 200.0
  gmse: 200.0
  ssim: 1.0
  perceptual: 0.0      # feature distance in a frozen network (surrogates/models/perceptual.py); 0: off
  perceptual_backbone: flow_encoder   # the project's own flow encoder (model=fid_encoder), or vgg19 (local weights only)
  flow_encoder: ${paths.checkpoint_dir}/fid_encoder/model.ckpt   # trained on this dataset's training conditions
  perceptual_layers: null   # a weight per encoder stage; null: every stage, weight 1
  gmse_sigma: 1.0      # voxels
  gmse_gamma: 0.5
  wake_weight: 4.0     # extra GMSE weight inside the wake region (planning-relevant; the shipped recipe, docs/findings.md)
  under_weight: 0.0    # extra MSE/GMSE weight where the prediction is slower than the truth
  over_weight: 0.0     # ... and where it is faster (a wake predicted too fast hides the water the planner uses)
  wake_radius_m: 10.0
  shear_share: 0.0     # least share of the GMSE weight on the truth's shear layer, |1 - v/U| > shear_threshold (RANS: docs/rans.md); 0: off
  shear_threshold: 0.02
  adversarial_hold: 0  # batches trained on the content losses alone before the adversarial term
  adversarial_ramp: 0  # then batches over which it rises linearly to its weight
  vgg_weights: null
r1_gamma: 1.0
r1_every: 4
gradient_clip_val: 1.0
ema_decay: 0.993       # generator weight average per step (half-life ~100 steps); null: none. docs/findings.md: removes the epoch-to-epoch swing
ema_rampup: 0.25       # half-life at most this x steps so far (StyleGAN's ema_rampup)
ema_after_hold: false  # true: the average starts when the adversarial term does (after model.loss.adversarial_hold)
data_range: 1.0        # PSNR/SSIM range, in units of U
