# The embedded default: complex synthetic scenes rendered with pybullet in Jacquard's file layout.
# Generated on first use into root (about 2 minutes on 2 cores); `make data` does the same.
# Images are 480 px so every input size of the paper's study (224-480) can be read from them.
_target_: pegg.data.datamodules.SyntheticDataModule
root: ${paths.data_dir}/synthetic_jacquard_480
format: jacquard
scenes: 300
size: 480
objects: [1, 4]
background: cluttered
# which depth image the network reads: perfect (the renderer's) or stereo (the stereo-like sensor's,
# with noise and holes); both are written for every scene
depth: perfect
# depth holes (zero, NaN): fill = inpainted, as at inference (pegg.data.holes); keep = left at
# zero, as the shipped sim_* networks were trained (inference follows each network's rule)
holes: fill
input_size: 224
modality: rgbd
train_fraction: 0.9
batch_size: 8
num_workers: 2
seed: ${seed}
# The scenes' seed (`make data`'s), apart from the run's seed: runs with any seed share the set.
scene_seed: 0
augment: true
# the zoom augmentation's crop fractions [min, max] (docs/protocol.md section 4); above 1 zooms
# out (objects smaller: more metres per pixel); null: rotation only
zoom: [0.5, 1.0]
batches_per_epoch: null
# prepared dataset (pegg-prepare, README "Prepared datasets"): auto = read one when it matches,
# true = build it in prepare_data when missing or stale, false = always the raw files
prepared: auto
prepared_dir: null   # null: ROOT/.pegg-prepared (~/.cache/pegg/prepared if ROOT is read-only)
# also compare each source file's content hash with the one kept in the manifest (reads every
# file at setup: slower, but catches an edit that kept a file's size and modification time)
prepared_verify: false
