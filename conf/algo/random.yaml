# algo=random: uavswarm.workflows.algorithms.random_baseline.Params
name: random
nulls: jammer      # jammer | random (one uniform direction per UAV, held over the epoch)
