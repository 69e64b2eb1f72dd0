# @package _global_
# One run of the reconstruction-vs-planning sweep study: every epoch's checkpoint kept, 64^3,
# bf16-mixed on a CPU. The study: docs/findings.md (models, ablations and the evaluate command).
defaults:
  - override /trainer: cpu
data:
  resolution: 64
  batch_size: 4
trainer:
  max_epochs: 12
  precision: bf16-mixed
  log_every_n_steps: 10
callbacks:
  model_checkpoint:
    save_top_k: -1
