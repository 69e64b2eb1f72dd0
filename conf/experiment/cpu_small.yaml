# @package _global_
# A CPU run worth looking at: the full 550-condition synthetic set at 32^3.
defaults:
  - override /trainer: cpu
data:
  resolution: 32
  batch_size: 4
trainer:
  max_epochs: 8
  log_every_n_steps: 10
