_target_: lightning.Trainer
default_root_dir: ${paths.output_dir}
accelerator: cpu
devices: 1
precision: 32-true      # bf16-mixed also works on CPU
max_epochs: 10
min_epochs: 1
max_steps: -1           # optimiser steps: a GAN makes two per batch (G and D)
limit_train_batches: null
limit_val_batches: null
limit_test_batches: null
val_check_interval: null
accumulate_grad_batches: 1   # must stay 1: GANs optimise manually (clip with model.gradient_clip_val)
check_val_every_n_epoch: 1
log_every_n_steps: 5
num_sanity_val_steps: 0
deterministic: false
enable_progress_bar: true
