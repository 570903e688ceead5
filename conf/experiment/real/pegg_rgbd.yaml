# @package _global_
# pegg on rgbd for real cameras: the shared real schedule (real/base.yaml), fine-tuned from
# pretrained:sim_pegg_rgbd, trained for the shipped checkpoint `pretrained:real_pegg_rgbd`
# (python train.py experiment=real/pegg_rgbd).
defaults:
  - /experiment/real/base
  - override /model: pegg
  - override /modality: rgbd

task_name: real_pegg_rgbd
module:
  init_from: pretrained:sim_pegg_rgbd
