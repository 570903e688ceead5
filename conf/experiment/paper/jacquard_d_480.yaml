# @package _global_
# PEGG-Net, Jacquard depth, 480 px, with the official recipe.
#   python train.py experiment=paper/jacquard_d_480 data.root=/data/jacquard trainer=gpu
defaults:
  - override /data: jacquard
  - override /model: pegg
  - override /modality: d
  - override /budget: paper

task_name: paper/jacquard_d_480
data:
  train_fraction: 0.9
  input_size: 480
  augment: false       # Jacquard is trained without augmentation
# the published figure: % of held-out images with a correct grasp (rectangle metric)
paper:
  accuracy: 93.8
  table: Jacquard
