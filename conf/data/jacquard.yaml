# Jacquard dataset (54k images): ROOT/<part>/<object>/<n>_<object>_{RGB.png,perfect_depth.tiff,grasps.txt}
_target_: pegg.data.datamodules.JacquardDataModule
root: ${paths.data_dir}/jacquard
input_size: 224
modality: rgbd
depth: perfect       # perfect or stereo
train_fraction: 0.9
batch_size: 8
num_workers: 2
seed: ${seed}
augment: true
batches_per_epoch: null
