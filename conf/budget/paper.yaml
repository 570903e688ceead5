# @package _global_
# The official recipe (PEGG-Net's README and train.py, docs/protocol.md section 13): Adam, batch 8,
# 50 epochs of 1000 batches; D or RGB: lr 1e-3 dropped x0.1 at epoch 40; RGB-D: lr 1e-2
# dropped x0.1 at epochs 25 and 40. The lineage counts epochs from 1 and drops the rate before
# those epochs, that is after 24 and 39 finished epochs: milestones 24 and 39 here (Lightning
# counts from 0). The rate follows data.modality, so a sweep over modalities gets each one's
# recipe. The named experiments (experiment=paper/...) add the dataset settings (split 0.9,
# augmentation); run on a GPU (trainer=gpu).
recipe:
  lr: {d: 1.0e-3, rgb: 1.0e-3, rgbd: 1.0e-2}
  lr_milestones: {d: [39], rgb: [39], rgbd: [24, 39]}
data:
  batch_size: 8
  num_workers: 8
  batches_per_epoch: 1000
trainer:
  max_epochs: 50
module:
  lr: ${recipe.lr.${data.modality}}
  lr_milestones: ${recipe.lr_milestones.${data.modality}}
  lr_gamma: 0.1
