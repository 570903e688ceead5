model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "best-epoch{epoch:03d}-acc{val/acc:.3f}"
  auto_insert_metric_name: false
  monitor: val/acc
  mode: max
  save_top_k: 1
  save_last: true
progress_bar:
  _target_: lightning.pytorch.callbacks.TQDMProgressBar
  refresh_rate: 10
model_summary:
  _target_: pegg.training.callbacks.NetworkSummary
grasp_images:
  _target_: pegg.training.callbacks.GraspImageLogger
  num_images: 4
  every_n_epochs: 1
  out_dir: ${paths.output_dir}/images
lr_monitor:
  _target_: pegg.training.callbacks.LearningRateLogger
