# @package _global_
# Ablation combination: downsampling=maxpool, activation=mish, loss=smooth_l1
defaults:
  - override /downsampling: maxpool
  - override /activation: mish
  - override /loss: smooth_l1
