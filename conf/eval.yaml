# Evaluation entry point: python eval.py ckpt_path=/path/to/best.ckpt data=cornell data.root=...
# data.modality and data.input_size default to the checkpoint's; setting another modality is an error.
# Peak detection and the metric's thresholds are the checkpoint's (module.detection, module.metric).
defaults:
  - paths: default
  - data: synthetic
  - hydra: default
  - _self_

task_name: eval
seed: 42
ckpt_path: ???
# which split to score: test or val
split: test
# how many pictures of predicted grasps to write (the most confident images)
num_pictures: 8
# also write jacquard_output.txt, the lineage's Jacquard simulated-grasp-trial submission (per
# image its name, then x;y;theta;w;h of the best grasp in the original image's pixels); Jacquard only
jacquard_output: false
data:
  modality: null
  input_size: null
  # null: the depth the checkpoint was trained on (its run's data.depth); perfect or stereo
  depth: null
  # null: the checkpoint's depth hole rule (its run's data.holes; keep for runs that predate it)
  holes: null
  augment: false

# where the network runs: auto (cuda when available), cpu or cuda
device: auto
# ckpt_path is what evaluation scores, not a run it continues: a used folder is always refused
hydra:
  callbacks:
    fresh_run_folder:
      resume_key: null
# physics-checked scoring (pegg-synth Jacquard data only): also execute each image's best grasp
# open loop with the simulator's gripper in pybullet; results.csv gains `lifted`, the summary
# `lift_rate`
physics: false
# with physics=true, also execute one labelled grasp per image (drawn with the image index as
# seed): results.csv gains `label_lifted`, the summary `label_lift_rate`, the lift rate of a
# network that hits the labels (the reference for `lift_rate`)
physics_labels: false
# how it runs (pegg.inference.GraspPredictor): torch, onnxruntime or openvino; auto (bf16 where
# the CPU computes bf16 natively, else fp32: pegg.cpu), fp32 or bf16 (int8: an int8 export);
# CPU threads of onnxruntime / openvino (null: their default)
backend: torch
precision: auto
threads: null
