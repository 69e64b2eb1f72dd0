# @package _global_
trainer:
  overfit_batches: 1
  max_epochs: 50
  check_val_every_n_epoch: 10
