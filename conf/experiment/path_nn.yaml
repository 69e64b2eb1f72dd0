# @package _global_
# python train.py experiment=path_nn model.planner=current   (or cfd)
defaults:
  - override /data: trajectories
  - override /model: path_nn
trainer:
  max_epochs: 40
  log_every_n_steps: 10
