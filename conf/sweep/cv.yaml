# @package _global_
# Cross-validation on Cornell: one setting trained on k folds of the split (data.fold rotates the
# start of the sample list by whole held-out blocks, docs/protocol.md section 3); the table lists
# each fold and their mean +- std. With data.train_fraction 0.9 there are 10 distinct folds.
#   python train.py -m sweep=cv data.root=/data/cornell              # folds 0-4 (k=5)
#   python train.py -m sweep=cv k=10 data.root=/data/cornell         # all ten folds
#   python train.py -m sweep=cv data.fold=0,1,2,3,4 modality=d,rgbd  # a column per modality
#   python train.py -m sweep=cv experiment=paper/cornell_rgbd_224 data.root=/data/cornell
defaults:
  - base/common
  - override /data: cornell

sweep_name: cv
# how many folds to run (0 .. k-1); data.fold=... on the command line names them instead
k: 5
hydra:
  sweeper:
    params:
      data.fold: range(0,${k})
  callbacks:
    results:
      title: "Cross-validation (Cornell, data.fold): accuracy %"
      rows: data.fold
      columns: modality
      metric: test/acc
      mean_std: true
