# @package _global_
# Ablation combination: downsampling=strided, activation=mish, loss=mse
defaults:
  - override /downsampling: strided
  - override /activation: mish
  - override /loss: mse
