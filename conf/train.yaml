# Training entry point: python train.py model=pegg data=jacquard data.root=/path/to/jacquard
# Every group below can be swapped on the command line (see README.md, "Configuration"); single
# values are plain keys (data.input_size=480). Later entries override earlier ones, and the command
# line overrides them all: a budget sets the schedule, a sweep or an experiment may change it, and
# what you type (or a sweep sweeps) is never overridden.
defaults:
  - _self_
  - paths: default
  - hydra: default
  - data: synthetic
  - model: pegg
  - loss: smooth_l1
  - modality: rgbd
  - activation: null
  - downsampling: null
  - ablation: null
  - trainer: cpu
  - logger: wandb
  - callbacks: default
  - budget: null
  - sweep: null
  - experiment: null

task_name: train
seed: 42
# resume a run: ckpt_path=/path/to/last.ckpt
ckpt_path: null
# evaluate the best checkpoint on the test split after fitting
test: true
# channels_last memory format for the network and its inputs (pair it with bf16-mixed on CPU)
channels_last: true

module:
  _target_: pegg.training.module.GraspModule
  model: ${model}
  loss: ${loss}
  lr: 1.0e-3
  weight_decay: 0.0
  lr_step: null
  lr_gamma: 0.5
  # epochs (from 0) after which lr is multiplied by lr_gamma, e.g. [24, 39]; not with lr_step
  lr_milestones: null
  # fine-tuning: +module.init_from=pretrained:NAME (or a checkpoint file) starts from that
  # network's weights only (docs/configuration.md, "Fine-tuning"); train.py reads and removes it
  modality: ${data.modality}
  input_size: ${data.input_size}
  channels_last: ${channels_last}
  detection:
    k: 1
    min_distance: 20
    threshold: 0.2
  metric:
    iou_threshold: 0.25
    angle_threshold: 30.0
    iou: raster

# where the sweep results callback finds each run's score
objective: val/acc
