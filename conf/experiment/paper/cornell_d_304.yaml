# @package _global_
# PEGG-Net, Cornell object-wise, depth, 304 px, with the official recipe.
#   python train.py experiment=paper/cornell_d_304 data.root=/data/cornell trainer=gpu
defaults:
  - override /data: cornell
  - override /model: pegg
  - override /modality: d
  - override /budget: paper

task_name: paper/cornell_d_304
data:
  train_fraction: 0.9
  input_size: 304
  split: object        # the paper's Cornell tables are object-wise
  augment: true        # random 90-degree rotations and zooms (the lineage's --augment)
  seed: 10             # the lineage's --random-seed (the shuffle of data.split=image)
# the published figure: % of held-out images with a correct grasp (rectangle metric)
paper:
  accuracy: 93.3
  table: Cornell object-wise, by input size
