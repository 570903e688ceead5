# @package _global_
# Shared by the conf/experiment/real/ recipes: networks for real cameras, fine-tuned from their
# pretrained:sim_* counterparts (module.init_from, weights only) on the realistic set
# (data=synthetic_real, `make data-real`: three sensor models, their depth read), 128 px input,
# with scale augmentation: the zoom's crop fractions widened from the published [0.5, 1.0] to
# [0.5, 1.4], so each network sees objects from 2x larger to 1.4x smaller than the data shows
# them (0.71-2x the data's metres per pixel; the data alone spans about 3x: camera 0.35-0.8 m,
# 35-55 degree field of view). Depth holes are filled as at inference (pegg.data.holes). The
# same budget for all four: 30 epochs of 100 batches of 8 (3,000 Adam steps at lr 1e-3, divided
# by 10 after epochs 20 and 26), bf16-mixed + channels_last, validation on the held-out 10 %
# (150 scenes) every 5 epochs, the best by val/acc kept. Run each with OMP_NUM_THREADS=1 (one
# thread; two recipes side by side fill the 2 cores); CSV log only (no W&B process).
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
  lr_milestones: [20, 26]
  lr_gamma: 0.1
trainer:
  max_epochs: 30
  check_val_every_n_epoch: 5
  num_sanity_val_steps: 0
  log_every_n_steps: 20
callbacks:
  grasp_images:
    every_n_epochs: 10
channels_last: true
