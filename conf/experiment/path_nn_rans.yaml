# @package _global_
# The shipped RANS path approximators: python train.py experiment=path_nn_rans model.planner=current (or cfd)
# Current_NN / CFD_NN imitating the exact planner's routes over the RANS training conditions at
# 128^3 (datasets/rans, its recorded split; 36 seeded and 36 random face starts each).
defaults:
  - override /data: trajectories_rans
  - override /model: path_nn
task_name: rans
trainer:
  max_epochs: 40
  log_every_n_steps: 10
