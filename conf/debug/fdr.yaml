# @package _global_
# One batch of train and val, no checkpoints or loggers written; keeps the chosen accelerator
# (trainer=gpu debug=fdr runs that batch on the GPU), on one device.
trainer:
  fast_dev_run: true
  devices: 1
data:
  num_workers: 0
