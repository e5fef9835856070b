# algo=xgb: uavswarm.workflows.algorithms.xgb.Params (tested equal to the dataclass defaults)
name: xgb
xgb_trees: 300
xgb_max_depth: 8
xgb_learning_rate: 0.1
