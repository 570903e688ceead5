# @package _global_
# The paper's ablation table (Cornell, 480 px): 4 combinations x 2 modalities = 8 runs.
#   python train.py -m sweep=ablation                       # paper budget (GPU)
#   python train.py -m sweep=ablation budget=cpu data.input_size=96 data=synthetic
#   python train.py -m sweep=ablation budget=smoke data.input_size=64   # a few steps per run
defaults:
  - base/common
  - override /model: pegg

sweep_name: ablation
hydra:
  sweeper:
    params:
      ablation: maxpool_mish_smoothl1,strided_relu_smoothl1,strided_mish_mse,strided_mish_smoothl1
      modality: d,rgbd
      data.input_size: 480
  callbacks:
    results:
      title: "Ablation (Cornell object-wise, 480 px in the paper): accuracy %"
      rows: ablation
      columns: modality
      metric: test/acc
      published:
        maxpool_mish_smoothl1: {d: 51.7, rgbd: 78.7}
        strided_relu_smoothl1: {d: 71.9, rgbd: 71.9}
        strided_mish_mse: {d: 62.9, rgbd: 83.1}
        strided_mish_smoothl1: {d: 87.6, rgbd: 91.0}
