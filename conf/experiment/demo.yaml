# @package _global_
# `make demo`: PEGG-Net, RGB-D, on the synthetic default, a CPU-sized schedule (trainer=cpu:
# precision auto, bf16 only where the CPU has native bf16).
defaults:
  - override /data: synthetic
  - override /model: pegg
  - override /trainer: cpu

task_name: demo
data:
  input_size: 128
  batch_size: 8
  num_workers: 1
  batches_per_epoch: 30
trainer:
  # 9 epochs of 30 batches fit `make demo` in 10 minutes on 2 AVX2 cores (about 34 s an epoch in
  # fp32); the 15-epoch run's best held-out epoch was its 9th (docs/results.md, "make demo")
  max_epochs: 9
  num_sanity_val_steps: 0
