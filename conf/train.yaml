# Training entry point: python train.py model=patchgan [experiment=cpu_small] [debug=fdr]
defaults:
  - _self_
  - data: synthetic
  - model: patchgan
  - trainer: cpu
  - callbacks: default
  - logger: default
  - paths: default
  - experiment: null
  - hparams_search: null
  - debug: null

task_name: train
seed: 0
ckpt_path: null   # resume from this checkpoint
allow_slow_bf16: false   # keep trainer.precision=bf16-* on a CPU without native bf16 (else 32-true, surrogates/hardware.py)
init_from: null   # warm start: copy the tensors of this checkpoint that fit (e.g. 64^3 -> 128^3 weights)
optimized_metric: val/psnr   # what train.py returns to a sweeper (conf/hparams_search/)
train: true
test: false

hydra:
  run:
    dir: ${paths.run_dir}
  sweep:
    dir: ${paths.root_dir}/multirun/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
