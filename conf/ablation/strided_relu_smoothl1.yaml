# @package _global_
# Ablation combination: downsampling=strided, activation=relu, loss=smooth_l1
defaults:
  - override /downsampling: strided
  - override /activation: relu
  - override /loss: smooth_l1
