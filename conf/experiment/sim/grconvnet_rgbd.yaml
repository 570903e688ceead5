# @package _global_
# grconvnet on rgbd for the simulator: the shared sim schedule (sim/base.yaml), trained for
# the shipped checkpoint `pretrained:sim_grconvnet_rgbd` (python train.py experiment=sim/grconvnet_rgbd).
defaults:
  - /experiment/sim/base
  - override /model: grconvnet
  - override /modality: rgbd

task_name: sim_grconvnet_rgbd
