# @package _global_
# Hyperparameter search with hydra-optuna-sweeper (pip install -e '.[optuna]'), maximising val/acc.
#   python train.py -m sweep=optuna                     # 20 trials, paper budget
#   python train.py -m sweep=optuna budget=smoke data.input_size=64 hydra.sweeper.n_trials=2
defaults:
  - base/common
  - override /hydra/sweeper: optuna

sweep_name: optuna
objective: val/acc
hydra:
  sweeper:
    _target_: hydra_plugins.hydra_optuna_sweeper.optuna_sweeper.OptunaSweeper
    direction: maximize
    study_name: pegg_${model.name}_${data.modality}
    storage: null
    n_trials: 20
    n_jobs: 1
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: ${seed}
      n_startup_trials: 5
    params:
      module.lr: tag(log, interval(1e-4, 1e-2))
      data.batch_size: choice(4, 8, 16)
      loss.beta: interval(0.1, 2.0)
  callbacks:
    results:
      title: "Optuna search: val/acc %"
      metric: val/acc_best
