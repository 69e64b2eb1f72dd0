# Checkpoints go to the run's own folder (outputs/train/<model>/<time>/checkpoints/, ignored by
# git); shipping one is explicit: python -m surrogates.checkpoints export RUN_CKPT --to FILE.
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "epoch{epoch:04d}-step{step:06d}"
  auto_insert_metric_name: false
  save_last: true
  enable_version_counter: false   # last.ckpt is also written by preemption_checkpoint: overwrite, never last-v1.ckpt
  save_top_k: 1          # -1 keeps every epoch's checkpoint (experiment=sweep_study sets it)
  every_n_epochs: 1
progress_bar:
  _target_: lightning.pytorch.callbacks.TQDMProgressBar
  refresh_rate: 5        # a refresh per step costs a host sync and a terminal write each step
# last.ckpt every 5 minutes of training and on SIGTERM (timeout, kill, SLURM preemption), so a
# stopped run loses at most ~5 minutes: resume with ckpt_path=last (or the file's path).
preemption_checkpoint:
  _target_: surrogates.training.callbacks.PreemptionCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  every_minutes: 5
# conditions trained/validated on, the resolved run config and the hardware, in every checkpoint
provenance:
  _target_: surrogates.training.callbacks.Provenance
