# @package _global_
# The paper's schedule (its lineage: Adam lr 1e-3, batch 8, 1000 batches per epoch): the default for
# GPU users. About 50 epochs on Cornell at 480 px; run with trainer=gpu.
data:
  batch_size: 8
  num_workers: 8
  batches_per_epoch: 1000
trainer:
  max_epochs: 50
module:
  lr: 1.0e-3
