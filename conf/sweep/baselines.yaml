# @package _global_
# Baselines against PEGG-Net at a small and a large input (RGB-D): the paper's "a larger input
# brings in the background" comparison. 4 models x 2 sizes = 8 runs.
#   python train.py -m sweep=baselines             # paper budget (GPU)
#   python train.py -m sweep=baselines budget=smoke data.input_size=64,96
defaults:
  - base/common

sweep_name: baselines
hydra:
  sweeper:
    params:
      model: ggcnn,ggcnn2,grconvnet,pegg
      data.input_size: 224,480
      modality: rgbd
  callbacks:
    results:
      title: "Baselines (Cornell object-wise, RGB-D): accuracy %"
      rows: model
      columns: data.input_size
      metric: test/acc
      published:
        ggcnn: {"480": 74.2}
        ggcnn2: {"480": 88.8}
        grconvnet: {"480": 70.8}
        pegg: {"224": 98.9, "480": 91.0}
