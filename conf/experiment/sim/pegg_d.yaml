# @package _global_
# pegg on d for the simulator, trained for the shipped checkpoint `pretrained:sim_pegg_d`
# (python train.py experiment=sim/pegg_d). NOT the shared 7,000-step schedule of sim/base.yaml:
# the shipped network was trained earlier for 4 epochs of 100 batches (400 Adam steps, lr 1e-3,
# validation after epoch 4), and this recipe keeps exactly that schedule so the command on its
# card reproduces it; it is not comparable with the other three recipes (see the README).
defaults:
  - /experiment/sim/base
  - override /model: pegg
  - override /modality: d

task_name: sim_pegg_d
module:
  lr: 1.0e-3
  lr_milestones: null
  lr_step: 4
  lr_gamma: 0.5
trainer:
  max_epochs: 4
  check_val_every_n_epoch: 4
callbacks:
  grasp_images:
    every_n_epochs: 4
