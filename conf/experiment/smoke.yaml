# @package _global_
# Seconds-long end-to-end run: 12 conditions at 32^3, narrow networks, one epoch.
defaults:
  - override /trainer: cpu
data:
  resolution: 32
  path: ${paths.data_dir}/smoke_32.h5
  build_speeds: "1:4:1"
  build_angles: "0:40:20"
  batch_size: 2
trainer:
  max_epochs: 1
  limit_train_batches: 3
  limit_val_batches: 1
  log_every_n_steps: 1
