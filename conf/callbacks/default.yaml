model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best
  monitor: val/acc
  mode: max
  save_top_k: 1
  save_last: true
model_summary:
  _target_: pegg.training.callbacks.NetworkSummary
grasp_images:
  _target_: pegg.training.callbacks.GraspImageLogger
  num_images: 4
  every_n_epochs: 1
  out_dir: ${paths.output_dir}/images
lr_monitor:
  _target_: pegg.training.callbacks.LearningRateLogger
