# @package _global_
# pegg on rgbd for the simulator: the shared sim schedule (sim/base.yaml) with the official
# PEGG-Net RGB-D learning rate (1e-2, cut to 0.1x at half and four fifths of the run, as the
# official 50-epoch recipe's epochs 25 and 40), trained for the shipped checkpoint
# `pretrained:sim_pegg_rgbd` (python train.py experiment=sim/pegg_rgbd).
defaults:
  - /experiment/sim/base
  - override /model: pegg
  - override /modality: rgbd

task_name: sim_pegg_rgbd
module:
  lr: 1.0e-2
  lr_milestones: [35, 56]
  lr_gamma: 0.1
