# @package _global_
# Hyperparameter search with Optuna (pip install -e '.[search]'):
#   python train.py -m hparams_search=optuna model=patchgan experiment=sweep_study
# Each trial returns `optimized_metric` from train(); direction says which way is better.
defaults:
  - override /hydra/sweeper: optuna

optimized_metric: val/psnr

hydra:
  mode: MULTIRUN
  sweeper:
    _target_: hydra_plugins.hydra_optuna_sweeper.optuna_sweeper.OptunaSweeper
    storage: null
    study_name: null
    n_jobs: 1
    direction: maximize
    n_trials: 20
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 1234
      n_startup_trials: 8
    params:
      model.optimizer_g.lr: tag(log, interval(5e-5, 5e-4))
      model.optimizer_d.lr: tag(log, interval(5e-5, 5e-4))
      model.r1_gamma: tag(log, interval(0.01, 10.0))
      model.loss.wake_weight: choice(0, 2, 4, 8)
