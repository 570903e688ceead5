# Lightning DDP on this machine's CPUs: 2 processes talking over gloo, no SyncBatchNorm (a CUDA
# feature), fp32. data.batch_size is per process: each step sees devices x data.batch_size
# images, and an epoch of data.batches_per_epoch batches is split between the processes.
defaults:
  - default
accelerator: cpu
devices: 2
num_nodes: 1
strategy:
  _target_: lightning.pytorch.strategies.DDPStrategy
  process_group_backend: gloo
sync_batchnorm: false
precision: 32-true
