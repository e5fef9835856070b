name: rf
rf_trees: 60
rf_max_depth: 24
rf_min_samples_leaf: 2
