# Prepared datasets: pegg-prepare data=jacquard data.root=/path/to/jacquard [data.input_size=480]
# Decodes, crops or resizes and normalises every sample once into memory-mapped arrays that the
# data modules then read (data.prepared: auto or true; README "Prepared datasets"). Composed from
# the same data and modality groups as train.yaml, so a training run with the same data settings
# finds it. data.num_workers processes do the work; data.prepared_dir says where it goes.
defaults:
  - _self_
  - paths: default
  - hydra: default
  - data: synthetic
  - modality: rgbd

task_name: prepare
seed: 42
# verify=true: hash every source file to decide whether an existing prepared folder still matches
# (slower than the size and modification-time check, and certain; data.prepared_verify in training)
verify: false
