# @package _global_
# One batch of train and val, no checkpoints or loggers written.
trainer:
  fast_dev_run: true
  accelerator: cpu
  devices: 1
data:
  num_workers: 0
