# @package _global_
# Baselines against PEGG-Net at a small and a large input (RGB-D): the paper's "a larger input
# brings in the background" comparison. 4 models x 2 sizes = 8 runs.
#   python train.py -m sweep=baselines             # paper budget (GPU)
#   python train.py -m sweep=baselines budget=smoke
sweep_name: baselines
logger:
  wandb:
    group: ${sweep_name}
hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.log_dir}/sweeps/${sweep_name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      model: ggcnn,ggcnn2,grconvnet,pegg
      input_size: "'224','480'"
      modality: rgbd
  callbacks:
    results:
      _target_: pegg.sweeps.SweepResults
      title: "Baselines (Cornell object-wise, RGB-D): accuracy %"
      rows: model
      columns: input_size
      metric: test/acc
      published:
        ggcnn: {"480": 74.2}
        ggcnn2: {"480": 88.8}
        grconvnet: {"480": 70.8}
        pegg: {"224": 98.9, "480": 91.0}
