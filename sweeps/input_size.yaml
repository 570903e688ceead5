# @package _global_
# The paper's input-size table (Cornell object-wise): PEGG-Net at 4 sizes x 2 modalities = 8 runs.
#   python train.py -m sweep=input_size            # paper budget (GPU)
#   python train.py -m sweep=input_size budget=smoke
defaults:
  - override /model: pegg

sweep_name: input_size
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
      input_size: "'224','304','320','480'"
      modality: d,rgbd
  callbacks:
    results:
      _target_: pegg.sweeps.SweepResults
      title: "PEGG-Net by input size (Cornell object-wise): accuracy %"
      rows: input_size
      columns: modality
      metric: test/acc
      published:
        "224": {d: 94.4, rgbd: 98.9}
        "304": {d: 93.3, rgbd: 94.4}
        "320": {d: 94.4, rgbd: 96.6}
        "480": {d: 87.6, rgbd: 91.0}
