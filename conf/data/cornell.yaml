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
