# algo=gradient: uavswarm.workflows.algorithms.gradient.Params (GradientConfig + task; tested equal)
name: gradient
task: dataset      # it plans one-epoch finals: the continuous data set (or evaluate.py's gradient row)
kind: continuous
shard: null
num_shards: 1
starts: 8          # random starts per scene (the formation plan is one more)
steps: 100         # projected Adam steps
lr: 1.0            # Adam's step, metres
penalty: 0.01      # initial weight of the squared separation shortfall (per m^2), grown ...
penalty_growth: 10000.0   # ... by this factor over the run
