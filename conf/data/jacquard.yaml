# Jacquard dataset (54k images): ROOT/<part>/<object>/<n>_<object>_{RGB.png,perfect_depth.tiff,grasps.txt}
_target_: pegg.data.datamodules.JacquardDataModule
root: ${paths.data_dir}/jacquard
input_size: 224
modality: rgbd
depth: perfect       # perfect or stereo
holes: fill          # depth holes inpainted (fill) or left at zero (keep); pegg.data.holes
train_fraction: 0.9
batch_size: 8
num_workers: 2
seed: ${seed}
augment: true
batches_per_epoch: null
# prepared dataset (pegg-prepare, README "Prepared datasets"): auto = read one when it matches,
# true = build it in prepare_data when missing or stale, false = always the raw files
prepared: auto
prepared_dir: null   # null: ROOT/.pegg-prepared (~/.cache/pegg/prepared if ROOT is read-only)
# also compare each source file's content hash with the one kept in the manifest (reads every
# file at setup: slower, but catches an edit that kept a file's size and modification time)
prepared_verify: false
