# @package _global_
# Shared by the conf/experiment/real/ recipes: networks for real cameras, fine-tuned from their
# pretrained:sim_* counterparts (module.init_from, weights only) on the realistic set
# (data=synthetic_real, `make data-real`: three sensor models, their depth read), 128 px input,
# with scale augmentation: the zoom's crop fractions widened from the published [0.5, 1.0] to
# [0.5, 1.4], so each network sees objects from 2x larger to 1.4x smaller than the data shows
# them (0.71-2x the data's metres per pixel; the data alone spans about 3x: camera 0.35-0.8 m,
# 35-55 degree field of view). The same budget for all four: 3 epochs of 100 batches of 8
# (300 Adam steps at lr 1e-3: what the CPU time of the day allowed, see docs/results.md),
# bf16-mixed + channels_last, validation on the held-out 10 % (150 scenes) after epoch 3
# (the checkpoint shipped). Run each with
# OMP_NUM_THREADS=1 (one thread); CSV log only (no W&B process).
defaults:
  - override /data: synthetic_real
  - override /trainer: cpu
  - override /logger: csv

data:
  batch_size: 8
  num_workers: 1
  batches_per_epoch: 100
  zoom: [0.5, 1.4]
module:
  lr: 1.0e-3
  lr_milestones: null
trainer:
  max_epochs: 3
  check_val_every_n_epoch: 3
  num_sanity_val_steps: 0
  log_every_n_steps: 20
callbacks:
  grasp_images:
    every_n_epochs: 3
channels_last: true
