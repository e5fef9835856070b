# SLURM through submitit: `python train.py -m hydra/launcher=slurm algo=knn,rf,xgb rule=1,2,3`
# Adjust to your cluster (partition, account, time). Tested here with `hydra/launcher=submitit_local`.
defaults:
  - submitit_slurm

timeout_min: 180
cpus_per_task: 8
gpus_per_node: 0
tasks_per_node: 1
mem_gb: 32
nodes: 1
partition: null
array_parallelism: 64
