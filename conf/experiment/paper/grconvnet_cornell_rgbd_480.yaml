# @package _global_
# GR-ConvNet, Cornell object-wise, RGB-D, 480 px, with the official recipe.
#   python train.py experiment=paper/grconvnet_cornell_rgbd_480 data.root=/data/cornell trainer=gpu
defaults:
  - override /data: cornell
  - override /model: grconvnet
  - override /modality: rgbd
  - override /budget: paper

task_name: paper/grconvnet_cornell_rgbd_480
data:
  train_fraction: 0.9
  input_size: 480
  split: object        # the paper's Cornell tables are object-wise
  augment: true        # random 90-degree rotations and zooms (the lineage's --augment)
  seed: 10             # the lineage's --random-seed (the shuffle of data.split=image)
# the published figure: % of held-out images with a correct grasp (rectangle metric)
paper:
  accuracy: 70.8
  table: Cornell object-wise at 480 px, baselines re-trained
