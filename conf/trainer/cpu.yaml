# CPU: precision auto = bf16-mixed where the CPU computes bf16 natively (AMX, AVX512-BF16),
# 32-true otherwise (pegg.cpu; emulated bf16 is slower than fp32). Pair bf16 with channels_last=true.
defaults:
  - default
accelerator: cpu
devices: 1
precision: auto
