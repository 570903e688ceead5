# Cornell grasping dataset (885 images): ROOT/01..10/pcdXXXX{r.png,.txt,cpos.txt,cneg.txt}
_target_: pegg.data.datamodules.CornellDataModule
root: ${paths.data_dir}/cornell
input_size: 224
modality: rgbd
split: object        # object-wise (the paper's table) or image
train_fraction: 0.9
fold: 0              # cross-validation fold: rotates the start of the sorted list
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
