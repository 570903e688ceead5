# @package _global_
# Shared by the conf/experiment/sim/ recipes: the approach-view synthetic set (data=synthetic_sim,
# `make data-sim`), stereo-like depth, 128 px input, 70 epochs of 100 batches of 8 (7000 Adam
# steps; about 75 min for PEGG-Net, 50 for GR-ConvNet, 10 for GG-CNN2 on one thread of this
# 2-core machine) with the learning rate cut to 0.3x after epochs 40 and 60 (epoch-based, so the
# first N epochs of a longer run are an N-epoch run), bf16-mixed + channels_last, validation on
# the held-out 10 % (240 scenes) every 5 epochs.
# Each recipe adds the model and modality (pegg_rgbd also the official PEGG-Net RGB-D learning
# rate, 1e-2); pegg_rgbd, ggcnn2_rgbd and grconvnet_rgbd have the same budget of steps, batches
# and input size (pegg_d keeps the 400-step schedule of its shipped network).
defaults:
  - override /data: synthetic_sim
  - override /trainer: cpu

data:
  batch_size: 8
  num_workers: 1
  batches_per_epoch: 100
module:
  lr: 1.0e-3
  lr_milestones: [40, 60]
  lr_gamma: 0.3
trainer:
  max_epochs: 70
  check_val_every_n_epoch: 5
  num_sanity_val_steps: 0
  log_every_n_steps: 20
callbacks:
  grasp_images:
    every_n_epochs: 10
channels_last: true
