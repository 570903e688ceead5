# @package _global_
# ggcnn2 on rgbd for real cameras: the shared real schedule (real/base.yaml), fine-tuned from
# pretrained:sim_ggcnn2_rgbd, trained for the shipped checkpoint `pretrained:real_ggcnn2_rgbd`
# (python train.py experiment=real/ggcnn2_rgbd).
defaults:
  - /experiment/real/base
  - override /model: ggcnn2
  - override /modality: rgbd

task_name: real_ggcnn2_rgbd
module:
  init_from: pretrained:sim_ggcnn2_rgbd
