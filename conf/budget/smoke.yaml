# @package _global_
# Smoke budget: a few steps, to check that a configuration or a sweep runs end to end (what the
# tests use). Like every budget it sets the schedule only, never the input size: add
# data.input_size=64 for tiny inputs (it also replaces the size a sweep sweeps).
data:
  batch_size: 2
  num_workers: 0
  batches_per_epoch: 2
trainer:
  max_epochs: 1
  limit_val_batches: 2
  limit_test_batches: 2
  num_sanity_val_steps: 0
  log_every_n_steps: 1
callbacks:
  grasp_images:
    num_images: 2
