# checkpoints/best.ckpt: the epoch of the best val/acc (listed first: trainer.checkpoint_callback)
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best
  monitor: val/acc
  mode: max
  save_top_k: 1
  save_last: false
  enable_version_counter: false
# checkpoints/last.ckpt: every completed epoch, whatever val/acc did (resume from it)
last_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1
  enable_version_counter: false
model_summary:
  _target_: pegg.training.callbacks.NetworkSummary
grasp_images:
  _target_: pegg.training.callbacks.GraspImageLogger
  num_images: 4
  every_n_epochs: 1
  out_dir: ${paths.output_dir}/images
lr_monitor:
  _target_: pegg.training.callbacks.LearningRateLogger
