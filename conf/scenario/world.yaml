name: world
label: world           # results go to <out_dir>/worlds/<label>
n_uavs: 8
jammers:               # one start region [x_min, x_max, y_min, y_max] (m) per jammer, drawn uniformly
  - [0.0, 170.0, 500.0, 500.0]
motion:                # model: static | constant_velocity | patrol | random_walk | reactive (uavswarm.physics.jammers)
  model: static
scenes: 50             # test scenes drawn with the run's seed
scale_cells: true      # cells, corridor and jammer x range stretched by sqrt(N / 4)
altitude_m: null       # 3-D flight: [z_min, z_max] (m); null: the plane
train_scenes: 2000     # scenes in a world data set (the learners' rows, taught by a planner)
jammer_obs: position   # how PPO's environment observes the jammers: position (and velocity) | bearing (noisy)
bearing_noise_deg: 5.0
nulls: strongest        # strongest (each null at its strongest jammer) | optimised (the planners turn each by an offset)
inputs: null           # scenes from a csv of test inputs (one jammer): paper (the authors' 100) or a path
