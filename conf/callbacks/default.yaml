# Checkpoints go to the run's own folder (outputs/train/<model>/<time>/checkpoints/, ignored by
# git); shipping one is explicit: python -m surrogates.checkpoints export RUN_CKPT --to FILE.
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "epoch{epoch:04d}-step{step:06d}"
  auto_insert_metric_name: false
  save_last: true
  save_top_k: 1          # -1 keeps every epoch's checkpoint (experiment=sweep_study sets it)
  every_n_epochs: 1
progress_bar:
  _target_: lightning.pytorch.callbacks.TQDMProgressBar
  refresh_rate: 1
