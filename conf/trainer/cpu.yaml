# CPU: bf16 autocast (fast on CPUs with AVX512-BF16 / AMX); pair with channels_last=true.
defaults:
  - default
accelerator: cpu
devices: 1
precision: bf16-mixed
