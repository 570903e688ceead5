# Lightning DDP over all visible GPUs, on one or several nodes (set num_nodes on SLURM).
# data.batch_size is per process (per GPU): each step sees devices x num_nodes x data.batch_size
# images. SyncBatchNorm needs GPUs; on CPUs use trainer=ddp_cpu.
defaults:
  - default
accelerator: gpu
devices: -1
num_nodes: 1
strategy: ddp
sync_batchnorm: true
precision: bf16-mixed
