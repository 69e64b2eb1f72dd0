model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.checkpoint_dir}/${model.name}
  filename: "epoch{epoch:04d}"
  auto_insert_metric_name: false
  save_last: true
  save_top_k: 1
  every_n_epochs: 1
progress_bar:
  _target_: lightning.pytorch.callbacks.TQDMProgressBar
  refresh_rate: 1
