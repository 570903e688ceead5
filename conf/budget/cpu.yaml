# @package _global_
# CPU budget: what the README's tables used on a 2-core machine (precision auto: bf16-mixed on
# native bf16, else fp32; channels_last).
# Pass a small size with it (e.g. data.input_size=96): the paper's 480 px is a GPU budget.
data:
  batch_size: 8
  num_workers: 1
  batches_per_epoch: 30
trainer:
  max_epochs: 5
  precision: auto
  num_sanity_val_steps: 0
  log_every_n_steps: 10
channels_last: true
