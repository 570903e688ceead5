# @package _global_
# pegg on d for real cameras: the shared real schedule (real/base.yaml), fine-tuned from
# pretrained:sim_pegg_d, trained for the shipped checkpoint `pretrained:real_pegg_d`
# (python train.py experiment=real/pegg_d).
defaults:
  - /experiment/real/base
  - override /model: pegg
  - override /modality: d

task_name: real_pegg_d
module:
  init_from: pretrained:sim_pegg_d
