# @package _global_
# pegg on d for the simulator: the shared sim schedule (sim/base.yaml), trained for
# the shipped checkpoint `pretrained:sim_pegg_d` (python train.py experiment=sim/pegg_d).
defaults:
  - /experiment/sim/base
  - override /model: pegg
  - override /modality: d

task_name: sim_pegg_d
