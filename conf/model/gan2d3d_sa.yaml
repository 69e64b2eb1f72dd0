# 2D3DGAN with self-attention (3D), paper section 5, model 3
_target_: surrogates.models.gan.VolumeGAN
_recursive_: false
name: gan2d3d_sa
resolution: ${data.resolution}
paper_batch_size: 2
generator:
  _target_: surrogates.networks.gan2d3d.Gan2D3DGenerator
  resolution: ${data.resolution}
  latent_dim: 128
  embed_dim: 64
  encoder_width: 16
  encoder_max_width: 64
  lift_channels: 64
  min_channels: 8
  attention_heads: 1
  checkpoint_activations: false   # true: recompute activations in backward (128^3 in 16 GB; slower)
discriminator:
  _target_: surrogates.networks.gan2d3d.Gan2D3DDiscriminator
  resolution: ${data.resolution}
  base_channels: 16
  max_channels: 128
  spectral: true
  max_attention_resolution: 16   # attention at R/4, at most 16^3 tokens (R/8 at 128^3): R1's math kernel stores tokens^2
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
  wake_weight: 4.0     # extra GMSE weight inside the wake region (the PatchGAN recipe)
  under_weight: 0.0    # extra MSE/GMSE weight where the prediction is slower than the truth
  over_weight: 0.0     # ... and where it is faster (a wake predicted too fast hides the water the planner uses)
  wake_radius_m: 10.0
  shear_share: 0.0     # least share of the GMSE weight on the truth's shear layer (as patchgan.yaml); 0: off
  shear_threshold: 0.02
  vgg_weights: null
r1_gamma: 1.0
r1_every: 4
gradient_clip_val: 1.0
ema_decay: 0.993       # generator weight average per step (half-life ~100 steps); null: none. docs/findings.md: removes the epoch-to-epoch swing
ema_rampup: 0.25       # half-life at most this x steps so far (StyleGAN's ema_rampup)
ema_after_hold: false  # true: the average starts when the adversarial term does (after model.loss.adversarial_hold)
data_range: 1.0
