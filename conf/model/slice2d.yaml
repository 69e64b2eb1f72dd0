# Slice model ("Model 4"): SAGAN generator + PatchGAN discriminator, paper section 5, model 1
_target_: surrogates.models.gan.SliceGAN
_recursive_: false
name: slice2d
resolution: ${data.resolution}
paper_batch_size: 16
generator:
  _target_: surrogates.networks.slice2d.SliceGenerator
  resolution: ${data.resolution}
  latent_dim: 64
  embed_dim: 64
  base_channels: 128
  min_channels: 16
  attention_resolution: null   # default R/4
discriminator:
  _target_: surrogates.networks.slice2d.SliceDiscriminator
  resolution: ${data.resolution}
  base_channels: 32
  max_channels: 256
  n_layers: 3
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
  gmse_sigma: 1.0
  gmse_gamma: 0.5
  wake_weight: 0.0
  under_weight: 0.0    # extra MSE/GMSE weight where the prediction is slower than the truth
  over_weight: 0.0     # ... and where it is faster (a wake predicted too fast hides the water the planner uses)
  wake_radius_m: 10.0
  vgg_weights: null
r1_gamma: 1.0
r1_every: 4
gradient_clip_val: 1.0
ema_decay: 0.993       # generator weight average per step (half-life ~100 steps); null: none. docs/findings.md: removes the epoch-to-epoch swing
ema_rampup: 0.25       # half-life at most this x steps so far (StyleGAN's ema_rampup)
ema_after_hold: false  # true: the average starts when the adversarial term does (after model.loss.adversarial_hold)
data_range: 1.0
