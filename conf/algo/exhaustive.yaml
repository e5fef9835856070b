# algo=exhaustive: uavswarm.workflows.algorithms.exhaustive.Params (task fields only; tested equal)
name: exhaustive
task: dataset      # it plans one-epoch finals on the target grid: a data set (or evaluate.py's exhaustive row)
kind: discrete     # discrete: the 12,740 training runs; continuous: the test inputs, finals on the grid
shard: null
num_shards: 1
