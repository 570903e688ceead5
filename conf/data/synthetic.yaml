# The embedded default: complex synthetic scenes rendered with pybullet in Jacquard's file layout.
# Generated on first use into root (about 3 minutes on 2 cores); `make data` does the same.
_target_: pegg.data.datamodules.SyntheticDataModule
root: ${paths.data_dir}/synthetic_jacquard
format: jacquard
scenes: 240
size: 320
objects: [1, 4]
background: cluttered
input_size: 224
modality: rgbd
train_fraction: 0.9
batch_size: 8
num_workers: 2
seed: ${seed}
augment: true
batches_per_epoch: null
