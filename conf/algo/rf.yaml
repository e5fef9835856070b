# algo=rf: uavswarm.workflows.algorithms.rf.Params (tested equal to the dataclass defaults)
name: rf
rf_trees: 60
rf_max_depth: 24
rf_min_samples_leaf: 2
