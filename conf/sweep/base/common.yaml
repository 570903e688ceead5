# @package _global_
# What every sweep of conf/sweep/ shares (not a sweep itself: each one includes it first):
# a multirun into logs/sweeps/<sweep_name>/<time>/, one W&B group, and the results table at the end.
logger:
  wandb:
    group: ${sweep_name}
hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.log_dir}/sweeps/${sweep_name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    results:
      _target_: pegg.sweeps.SweepResults
