# @package _global_
# grconvnet on rgbd for real cameras: the shared real schedule (real/base.yaml), fine-tuned from
# pretrained:sim_grconvnet_rgbd, trained for the shipped checkpoint `pretrained:real_grconvnet_rgbd`
# (python train.py experiment=real/grconvnet_rgbd).
defaults:
  - /experiment/real/base
  - override /model: grconvnet
  - override /modality: rgbd

task_name: real_grconvnet_rgbd
module:
  init_from: pretrained:sim_grconvnet_rgbd
