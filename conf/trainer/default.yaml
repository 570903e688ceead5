# lightning.pytorch.Trainer with its flags listed (Lightning's defaults unless noted), so any of them
# can be set from the command line: trainer.max_epochs=5 trainer.limit_train_batches=0.1 ...
_target_: lightning.pytorch.Trainer
default_root_dir: ${paths.output_dir}
accelerator: cpu
devices: 1
num_nodes: 1
strategy: auto
precision: 32-true
max_epochs: 30
min_epochs: null
max_steps: -1
max_time: null
limit_train_batches: null
limit_val_batches: null
limit_test_batches: null
limit_predict_batches: null
overfit_batches: 0.0
fast_dev_run: false
val_check_interval: null
check_val_every_n_epoch: 1
num_sanity_val_steps: 2
log_every_n_steps: 10
enable_progress_bar: true
enable_model_summary: false  # pegg's NetworkSummary callback prints params and FLOPs
enable_checkpointing: true
accumulate_grad_batches: 1
gradient_clip_val: null
gradient_clip_algorithm: null
deterministic: false
benchmark: null
inference_mode: true
use_distributed_sampler: true
sync_batchnorm: false
profiler: null
detect_anomaly: false
reload_dataloaders_every_n_epochs: 0
