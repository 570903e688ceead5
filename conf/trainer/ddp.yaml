# Lightning DDP over all visible GPUs, on one or several nodes (set num_nodes on SLURM).
defaults:
  - default
accelerator: gpu
devices: -1
num_nodes: 1
strategy: ddp
sync_batchnorm: true
precision: bf16-mixed
