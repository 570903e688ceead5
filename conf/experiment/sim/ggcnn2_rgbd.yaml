# @package _global_
# ggcnn2 on rgbd for the simulator: the shared sim schedule (sim/base.yaml), trained for
# the shipped checkpoint `pretrained:sim_ggcnn2_rgbd` (python train.py experiment=sim/ggcnn2_rgbd).
defaults:
  - /experiment/sim/base
  - override /model: ggcnn2
  - override /modality: rgbd

task_name: sim_ggcnn2_rgbd
