# @package _global_
# GR-ConvNet, Jacquard RGB-D, 480 px, with the official recipe.
#   python train.py experiment=paper/grconvnet_jacquard_rgbd_480 data.root=/data/jacquard trainer=gpu
# The paper's Jacquard table gives this figure beside PEGG-Net's 480 px rows; it does not
# say at which input size the baseline's own result was obtained.
defaults:
  - override /data: jacquard
  - override /model: grconvnet
  - override /modality: rgbd
  - override /budget: paper

task_name: paper/grconvnet_jacquard_rgbd_480
data:
  train_fraction: 0.9
  input_size: 480
  augment: false       # Jacquard is trained without augmentation
# the published figure: % of held-out images with a correct grasp (rectangle metric)
paper:
  accuracy: 94.6
  table: Jacquard
