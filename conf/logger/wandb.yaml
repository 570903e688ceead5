# Weights & Biases, offline by default (no login, no network): `wandb sync <run dir>/wandb/offline-run-*`
# later; set logger.wandb.offline=false after `wandb login` to stream live. A CSV log is kept too.
defaults:
  - csv
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  project: pegg
  name: ${task_name}-${model.name}-${data.modality}-${data.input_size}
  group: null
  save_dir: ${paths.output_dir}
  offline: true
  log_model: false
  tags: []
