# Evaluation entry point: python eval.py ckpt_path=/path/to/best.ckpt data=cornell data.root=...
# data.modality and data.input_size default to the checkpoint's; setting another modality is an error.
defaults:
  - paths: default
  - data: synthetic
  - hydra: default
  - _self_

task_name: eval
seed: 42
ckpt_path: ???
# which split to score: test or val
split: test
# how many pictures of predicted grasps to write (best and worst images by quality)
num_pictures: 8
detection:
  k: 1
  min_distance: 20
  threshold: 0.2

data:
  modality: null
  input_size: null
  augment: false

# where the network runs: auto (cuda when available), cpu or cuda
device: auto
