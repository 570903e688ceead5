# SLURM through hydra-submitit-launcher (pip install -e '.[slurm]'):
#   python train.py -m hydra/launcher=slurm sweep=ablation trainer=ddp trainer.devices=4
# One SLURM job per run; with trainer=ddp each job uses tasks_per_node GPUs (one task per GPU).
defaults:
  - submitit_slurm

timeout_min: 720
nodes: ${oc.select:trainer.num_nodes,1}
gpus_per_node: 4
tasks_per_node: 4
cpus_per_task: 8
mem_gb: 64
partition: null
array_parallelism: 8
setup: []
