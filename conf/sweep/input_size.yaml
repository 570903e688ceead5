# @package _global_
# The paper's input-size table (Cornell object-wise): PEGG-Net at 4 sizes x 2 modalities = 8 runs.
#   python train.py -m sweep=input_size            # paper budget (GPU)
#   python train.py -m sweep=input_size budget=smoke data.input_size=64,96
defaults:
  - base/common
  - override /model: pegg

sweep_name: input_size
hydra:
  sweeper:
    params:
      data.input_size: 224,304,320,480
      modality: d,rgbd
  callbacks:
    results:
      title: "PEGG-Net by input size (Cornell object-wise): accuracy %"
      rows: data.input_size
      columns: modality
      metric: test/acc
      published:
        "224": {d: 94.4, rgbd: 98.9}
        "304": {d: 93.3, rgbd: 94.4}
        "320": {d: 94.4, rgbd: 96.6}
        "480": {d: 87.6, rgbd: 91.0}
