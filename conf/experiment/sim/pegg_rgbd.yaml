# @package _global_
# pegg on rgbd for the simulator: the shared sim schedule (sim/base.yaml), trained for
# the shipped checkpoint `pretrained:sim_pegg_rgbd` (python train.py experiment=sim/pegg_rgbd).
defaults:
  - /experiment/sim/base
  - override /model: pegg
  - override /modality: rgbd

task_name: sim_pegg_rgbd
