# @package _global_
# One run of the extrapolation study (docs/findings.md): 32^3, bf16-mixed, written under
# outputs/extrapolation/ so the sweep study's glob over outputs/train/ never picks it up.
# Add the range to withhold: 'data.holdout_angle=[45,50]' or 'data.holdout_speed=[4.0,5.0]'
# (every condition in it becomes test; none for the in-distribution reference).
defaults:
  - override /trainer: cpu
task_name: extrapolation
data:
  resolution: 32
  batch_size: 4
trainer:
  precision: bf16-mixed
  log_every_n_steps: 10
