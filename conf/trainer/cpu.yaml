_target_: lightning.Trainer
default_root_dir: ${paths.output_dir}
accelerator: cpu
devices: 1
precision: bf16-mixed   # the shipped models' precision: about 4x fp32's speed on a CPU with AMX; on one without native bf16 (AVX2) train() switches to 32-true with a warning (surrogates/hardware.py)
max_epochs: 12          # the shipped PatchGAN recipe (docs/findings.md); every epoch's checkpoint is kept by experiment=sweep_study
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
