# @package _global_
# Shared by the conf/experiment/sim/ recipes: the approach-view synthetic set (data=synthetic_sim,
# `make data-sim`), stereo-like depth, 128 px input, 8 epochs of 100 batches of 8 (800 Adam
# steps; 25-50 min for PEGG-Net on one thread of this shared 2-core machine) with the learning
# rate halved after 4 epochs (epoch-based, so the first N epochs of a longer run are an N-epoch
# run), bf16-mixed + channels_last, validation on the held-out 10 % (240 scenes) every 4 epochs.
# Each recipe adds the model and modality; all four have the same budget.
defaults:
  - override /data: synthetic_sim
  - override /trainer: cpu

data:
  batch_size: 8
  num_workers: 1
  batches_per_epoch: 100
module:
  lr: 1.0e-3
  lr_step: 4
  lr_gamma: 0.5
trainer:
  max_epochs: 8
  check_val_every_n_epoch: 4
  num_sanity_val_steps: 0
  log_every_n_steps: 20
callbacks:
  grasp_images:
    every_n_epochs: 4
channels_last: true
