# @package _global_
# Ablation combination: downsampling=strided, activation=mish, loss=smooth_l1
defaults:
  - override /downsampling: strided
  - override /activation: mish
  - override /loss: smooth_l1
